// Names and types of spec/container.md §3-§6, in one place for the writer, the reader and verify.
#pragma once

#include <hdf5.h>

#include <string>

#include "hdf5_util.hpp"

namespace metacell::format::layout {

inline const std::string kVtk = "/VTKHDF";
inline const std::string kPoints = "/VTKHDF/Points";
inline const std::string kConnectivity = "/VTKHDF/Connectivity";
inline const std::string kOffsets = "/VTKHDF/Offsets";
inline const std::string kTypes = "/VTKHDF/Types";
inline const std::string kNumberOfPoints = "/VTKHDF/NumberOfPoints";
inline const std::string kNumberOfCells = "/VTKHDF/NumberOfCells";
inline const std::string kNumberOfConnectivityIds = "/VTKHDF/NumberOfConnectivityIds";
inline const std::string kPointData = "/VTKHDF/PointData";
inline const std::string kCellData = "/VTKHDF/CellData";
inline const std::string kGlobalPointId = "/VTKHDF/PointData/GlobalPointId";
inline const std::string kMetaCellIdCells = "/VTKHDF/CellData/MetaCellId";

inline const std::string kRoot = "/MetaCell";
inline const std::string kBoundaryFaces = "/MetaCell/BoundaryFaces";
inline const std::string kTable = "/MetaCell/Table";
inline const std::string kFields = "/MetaCell/Fields";
inline const std::string kProvenance = "/MetaCell/Provenance";

inline std::string point_field(const std::string& name) { return kPointData + "/" + name; }
inline std::string field_group(const std::string& name) { return kFields + "/" + name; }

inline constexpr unsigned char kVtkTetra = 10;

// Compound types of the BBIO datasets (spec §5).
h5::Id bbio_node_type();   // Split f64, Left i64, Right i64, EntryOffset i64, EntryCount i64
h5::Id bbio_entry_type();  // Lo f64, LoMetaCell i64, Hi f64, HiMetaCell i64

}  // namespace metacell::format::layout
