#include "zstd_filter.h"

#include <stdlib.h>
#include <zstd.h>

/* H5Z_FLAG_REVERSE, spelled out so this file needs no HDF5 header. */
enum { kReverse = 0x0100 };

static size_t decompress(size_t nbytes, size_t *buf_size, void **buf) {
  const unsigned long long size = ZSTD_getFrameContentSize(*buf, nbytes);
  if (size == ZSTD_CONTENTSIZE_ERROR || size == ZSTD_CONTENTSIZE_UNKNOWN) return 0;
  void *out = malloc(size ? (size_t)size : 1);
  if (!out) return 0;
  const size_t got = ZSTD_decompress(out, (size_t)size, *buf, nbytes);
  if (ZSTD_isError(got) || got != size) {
    free(out);
    return 0; /* HDF5 reports a filter failure: corrupted or truncated chunk */
  }
  /* HDF5 hands filters malloc'ed buffers and frees the result with free(). */
  free(*buf);
  *buf = out;
  *buf_size = (size_t)size;
  return (size_t)size;
}

static size_t compress(int level, size_t nbytes, size_t *buf_size, void **buf) {
  const size_t bound = ZSTD_compressBound(nbytes);
  void *out = malloc(bound);
  if (!out) return 0;
  ZSTD_CCtx *cctx = ZSTD_createCCtx();
  if (!cctx) {
    free(out);
    return 0;
  }
  ZSTD_CCtx_setParameter(cctx, ZSTD_c_compressionLevel, level);
  ZSTD_CCtx_setParameter(cctx, ZSTD_c_checksumFlag, 1);
  ZSTD_CCtx_setParameter(cctx, ZSTD_c_contentSizeFlag, 1);
  const size_t got = ZSTD_compress2(cctx, out, bound, *buf, nbytes);
  ZSTD_freeCCtx(cctx);
  if (ZSTD_isError(got)) {
    free(out);
    return 0;
  }
  free(*buf);
  *buf = out;
  *buf_size = bound;
  return got;
}

size_t metacell_zstd_filter(unsigned int flags, size_t cd_nelmts, const unsigned int cd_values[],
                            size_t nbytes, size_t *buf_size, void **buf) {
  if (flags & kReverse) return decompress(nbytes, buf_size, buf);
  int level = cd_nelmts > 0 ? (int)cd_values[0] : METACELL_ZSTD_DEFAULT_LEVEL;
  if (level < 1 || level > ZSTD_maxCLevel()) level = METACELL_ZSTD_DEFAULT_LEVEL;
  return compress(level, nbytes, buf_size, buf);
}
