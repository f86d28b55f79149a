/* The zstd HDF5 filter (registered id 32015), shared by the in-process registration and the plugin. */
#ifndef METACELL_ZSTD_FILTER_H
#define METACELL_ZSTD_FILTER_H
#include <stddef.h>

#define METACELL_ZSTD_FILTER_ID 32015
#define METACELL_ZSTD_DEFAULT_LEVEL 3

#ifdef __cplusplus
extern "C" {
#endif
/* HDF5 H5Z_func_t. cd_values[0] = compression level. Frames carry their content size and a checksum,
 * so any zstd decoder can read them and a flipped bit is detected on read. */
size_t metacell_zstd_filter(unsigned int flags, size_t cd_nelmts, const unsigned int cd_values[],
                            size_t nbytes, size_t *buf_size, void **buf);
#ifdef __cplusplus
}
#endif
#endif
