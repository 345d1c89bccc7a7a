/*
 * digest.h - checksums and content digests: CRC-32 (IEEE 802.3, the
 * polynomial of zlib and PNG) for file integrity, FNV-1a 64 for short
 * content identifiers (model versions, corpus digests).  Not
 * cryptographic.  Pure functions, thread-safe.
 */
#ifndef SHG_DIGEST_H
#define SHG_DIGEST_H

#include <stddef.h>
#include <stdint.h>

#define SHG_FNV1A64_INIT 0xcbf29ce484222325ULL

uint32_t shg_crc32(const void *data, size_t n);
/* Continue an FNV-1a 64 hash (start from SHG_FNV1A64_INIT). */
uint64_t shg_fnv1a64(uint64_t h, const void *data, size_t n);

#endif
