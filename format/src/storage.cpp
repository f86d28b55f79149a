// Raw versus stored bytes of every dataset in a container, for the ingest report.
#include "hdf5_util.hpp"

namespace metacell::format {
namespace {

herr_t add_dataset(hid_t root, const char* name, const H5O_info_t* info, void* data) {
  if (info->type != H5O_TYPE_DATASET) return 0;
  auto& summary = *static_cast<StorageSummary*>(data);
  h5::Id ds(H5Dopen2(root, name, H5P_DEFAULT));
  if (!ds.valid()) return -1;
  h5::Id space(H5Dget_space(ds));
  h5::Id type(H5Dget_type(ds));
  const hssize_t elements = H5Sget_simple_extent_npoints(space);
  if (elements > 0) summary.raw_bytes += static_cast<std::int64_t>(elements) * static_cast<std::int64_t>(H5Tget_size(type));
  summary.stored_bytes += static_cast<std::int64_t>(H5Dget_storage_size(ds));
  ++summary.datasets;
  return 0;
}

}  // namespace

StorageSummary storage_summary(const std::filesystem::path& path) {
  h5::quiet_errors();
  register_zstd_filter();
  h5::Id file = h5::check(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), path.string() + ": cannot open");
  StorageSummary summary;
  h5::check(H5Ovisit(file, H5_INDEX_NAME, H5_ITER_NATIVE, add_dataset, &summary), path.string() + ": cannot list datasets");
  std::error_code ec;
  summary.file_bytes = static_cast<std::int64_t>(std::filesystem::file_size(path, ec));
  return summary;
}

}  // namespace metacell::format
