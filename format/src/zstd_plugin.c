/* HDF5 filter plugin entry points for h5dump, h5py and ParaView (found through HDF5_PLUGIN_PATH).
 * Only the H5PL/H5Z type declarations are used: no libhdf5 function is called or linked, so the
 * plugin works inside any host's HDF5 (serial or parallel). */
#include <H5PLextern.h>

#include "zstd_filter.h"

static const H5Z_class2_t kZstdClass = {
    H5Z_CLASS_T_VERS, (H5Z_filter_t)METACELL_ZSTD_FILTER_ID, 1, 1, "zstd", NULL, NULL,
    (H5Z_func_t)metacell_zstd_filter};

H5PL_type_t H5PLget_plugin_type(void) { return H5PL_TYPE_FILTER; }
const void *H5PLget_plugin_info(void) { return &kZstdClass; }
