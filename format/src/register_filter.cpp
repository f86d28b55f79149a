#include <hdf5.h>

#include "metacell/format.hpp"
#include "zstd_filter.h"

namespace metacell::format {

void register_zstd_filter() {
  if (H5Zfilter_avail(METACELL_ZSTD_FILTER_ID) > 0) return;
  static const H5Z_class2_t zstd_class = {
      H5Z_CLASS_T_VERS, static_cast<H5Z_filter_t>(METACELL_ZSTD_FILTER_ID), 1, 1, "zstd", nullptr,
      nullptr, metacell_zstd_filter};
  if (H5Zregister(&zstd_class) < 0) throw FormatError("cannot register the zstd HDF5 filter (32015)");
}

}  // namespace metacell::format
