/* A durable, bounded spool of records on disk: what a store-and-forward client keeps until
 * each of its sinks (readers) has delivered it, surviving a crash or a kill -9 of the process.
 *
 * Records are opaque bytes with a class, 0 .. GW_SPOOL_CLASSES-1, for the drop policy: when
 * the spool would exceed its size, the oldest records of the lowest class present go first
 * (class 0 before 1 before 2 ...), counted per class. Every record gets an id, increasing by
 * one per append and never reused (it is larger than every reader's cursor, even when the
 * spool was emptied).
 *
 * On disk, in one directory: segment files "spool-<16 hex digits: first id>.seg", appended to,
 * a new one when the current one reaches the segment size (the spool's size / 16, 64 KiB to
 * 16 MiB); one file "cursor-<reader>" per reader, the text "<id>\n" of the last record that
 * reader delivered, replaced by rename (atomic) and fsync'd in gw_spool_flush. A segment
 * every reader has passed is deleted then too, never before its cursors are on disk.
 * A record is a 24-byte header and its payload:
 *
 *   offset  0  u32 magic 0x31535747 ("GWS1" little-endian)
 *           4  u32 payload length (at most GW_SPOOL_RECORD_MAX)
 *           8  u64 id
 *          16  u8  class, then 3 bytes zero
 *          20  u32 CRC-32 (IEEE) of bytes 8..19 and the payload
 *          24  payload
 *
 * (integers little-endian). Opening scans every segment: a record that is short, of the
 * wrong magic, too long or fails its CRC ends its segment, which is truncated there (the torn
 * tail of a write cut off by a crash) and the bytes cut counted (gw_spool_stats' corrupt).
 * Appends are write(2)s: what was appended survives a killed process at once and a power
 * loss after the next gw_spool_flush (fdatasync of the segment).
 *
 * Thread-safe: one writer and any number of readers may call from their own threads. Returns
 * 0 or a negative errno with a message in err; never prints. */
#ifndef GW_IO_SPOOL_H
#define GW_IO_SPOOL_H

#include <stddef.h>
#include <stdint.h>

#include "base/err.h"

#define GW_SPOOL_CLASSES 4
#define GW_SPOOL_READERS 4
#define GW_SPOOL_RECORD_MAX (4u << 20)
#define GW_SPOOL_READER_NAME_MAX 32

struct gw_spool;

/* dir is created when missing (mode 0750). max_bytes: the bound on the segments' total size
 * (at least 256 KiB). readers: n_readers names (letters, digits, '_', '-'), each with its own
 * cursor; a reader is named by its index in later calls. */
int gw_spool_open(const char *dir, uint64_t max_bytes, const char *const *readers,
		  size_t n_readers, struct gw_spool **out, char err[GW_ERR_MAX]);
void gw_spool_close(struct gw_spool *sp);

/* Append one record; *id (may be NULL) its id. Drops older records by the policy above when
 * the spool would grow past its size. -EMSGSIZE for a payload over GW_SPOOL_RECORD_MAX. */
int gw_spool_append(struct gw_spool *sp, unsigned cls, const void *data, size_t len,
		    uint64_t *id, char err[GW_ERR_MAX]);

/* The record after the last one reader read (its read position starts after its cursor):
 * 1 with *rec filled, the payload copied into buf (size bytes; -ENOBUFS, position kept, when
 * it does not fit: *rec's len says how much is needed), 0 when there is none. */
struct gw_spool_rec {
	uint64_t id;
	unsigned cls;
	size_t len;
};
int gw_spool_next(struct gw_spool *sp, size_t reader, struct gw_spool_rec *rec, void *buf,
		  size_t size, char err[GW_ERR_MAX]);

/* Everything up to id (inclusive) was delivered by reader: its cursor. Lower than the cursor
 * already is: ignored. */
void gw_spool_commit(struct gw_spool *sp, size_t reader, uint64_t id);

/* Read again from the record after reader's cursor (what was read but never committed, as
 * after a lost connection whose transaction did not complete). */
void gw_spool_rewind(struct gw_spool *sp, size_t reader);

/* Segments fdatasync'd, changed cursors written and fsync'd, segments every reader passed
 * deleted. Call about once a second and before closing. */
int gw_spool_flush(struct gw_spool *sp, char err[GW_ERR_MAX]);

struct gw_spool_stats {
	uint64_t bytes;                          /* segments on disk */
	uint64_t records;                        /* records in them */
	uint64_t segments;
	uint64_t pending[GW_SPOOL_READERS];      /* records after each reader's cursor */
	uint64_t cursor[GW_SPOOL_READERS];
	uint64_t dropped[GW_SPOOL_CLASSES];      /* by the size bound, before every reader had them */
	uint64_t corrupt_bytes;                  /* cut from torn or damaged segments at open */
	uint64_t next_id;
};
void gw_spool_stats(struct gw_spool *sp, struct gw_spool_stats *st);

/* CRC-32 (IEEE 802.3, as zlib's crc32), continued from crc (0 to start). */
uint32_t gw_spool_crc32(uint32_t crc, const void *data, size_t len);

#endif
