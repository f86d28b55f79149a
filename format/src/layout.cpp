#include "layout.hpp"

#include <cstddef>

namespace metacell::format::layout {

h5::Id bbio_node_type() {
  h5::Id t(H5Tcreate(H5T_COMPOUND, sizeof(BBIONode)));
  H5Tinsert(t, "Split", offsetof(BBIONode, split), H5T_NATIVE_DOUBLE);
  H5Tinsert(t, "Left", offsetof(BBIONode, left), H5T_NATIVE_INT64);
  H5Tinsert(t, "Right", offsetof(BBIONode, right), H5T_NATIVE_INT64);
  H5Tinsert(t, "EntryOffset", offsetof(BBIONode, entry_offset), H5T_NATIVE_INT64);
  H5Tinsert(t, "EntryCount", offsetof(BBIONode, entry_count), H5T_NATIVE_INT64);
  return t;
}

h5::Id bbio_entry_type() {
  h5::Id t(H5Tcreate(H5T_COMPOUND, sizeof(BBIOEntry)));
  H5Tinsert(t, "Lo", offsetof(BBIOEntry, lo), H5T_NATIVE_DOUBLE);
  H5Tinsert(t, "LoMetaCell", offsetof(BBIOEntry, lo_metacell), H5T_NATIVE_INT64);
  H5Tinsert(t, "Hi", offsetof(BBIOEntry, hi), H5T_NATIVE_DOUBLE);
  H5Tinsert(t, "HiMetaCell", offsetof(BBIOEntry, hi_metacell), H5T_NATIVE_INT64);
  return t;
}

}  // namespace metacell::format::layout
