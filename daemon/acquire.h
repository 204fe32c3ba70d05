/* The acquisition thread: reads the source into the ring, never waits on processing unless
 * lossless (replay with realtime = false, where the file can wait).
 *
 * When the ring is full a live source keeps reading into a scratch block that is dropped and
 * counted; the next block is flagged as a gap. A lost device (read error) is closed and
 * reopened with backoff 0.5 s, doubling to 30 s, for as long as the daemon runs; the stream
 * index continues across the reopen and the next block is a gap. The end of the input (or
 * max_frames) and fatal input errors (a malformed log line) leave as a block with end set. */
#ifndef GW_ACQUIRE_H
#define GW_ACQUIRE_H

#include <stdbool.h>
#include <stdint.h>

#include "ring.h"
#include "source.h"

struct gw_acquire;

/* src must be open; the thread owns it until gw_acquire_stop(). max_frames 0 = no limit. */
int gw_acquire_start(struct gw_source *src, struct gw_ring *ring, bool lossless,
		     uint64_t max_frames, struct gw_acquire **out);

/* Stop (interrupting pacing and backoff waits), join, free. The source stays open. */
void gw_acquire_stop(struct gw_acquire *a);

/* Blocks dropped because the ring was full. */
uint64_t gw_acquire_dropped_blocks(const struct gw_acquire *a);

/* After an end block: the fatal error that ended the input, or NULL for a normal end. */
const char *gw_acquire_error(const struct gw_acquire *a);

/* The last device error and whether the source is currently lost (for status). */
bool gw_acquire_device_lost(const struct gw_acquire *a);

#endif
