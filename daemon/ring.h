/* Bounded lock-free single-producer / single-consumer ring of preallocated blocks between the
 * acquisition thread and the processing loop.
 *
 * The producer fills gw_ring_write_slot() in place and gw_ring_commit()s it; the consumer
 * reads gw_ring_read_slot() and gw_ring_release()s it. Indices are monotonic counters with
 * acquire/release ordering, so neither side locks or allocates. Two eventfds let each side
 * sleep in poll: data_fd becomes readable on a commit into an empty ring, space_fd on a
 * release from a full one. A side that found the ring empty (full) may clear its fd, must
 * then look at the ring again, and may sleep on the fd only if it is still empty (full);
 * a side that has not seen it empty (full) must not count on the fd.
 *
 * The ring itself is allocated on a GW_RING_ALIGN boundary: head (the producer's) and tail
 * (the consumer's) each have a cache line of their own, so that one side's stores do not
 * evict the line the other side is reading (false sharing). */
#ifndef GW_RING_H
#define GW_RING_H

#include <stddef.h>

#include "source.h"

#define GW_RING_ALIGN 64 /* bytes: a cache line of x86-64 and of most ARM cores */

struct gw_ring;

int gw_ring_new(size_t slots, uint32_t frames, uint32_t channels, struct gw_ring **out);
void gw_ring_free(struct gw_ring *r);

/* NULL when full. The slot's n_frames, gap_before and end are reset. */
struct gw_block *gw_ring_write_slot(struct gw_ring *r);
void gw_ring_commit(struct gw_ring *r);
/* NULL when empty. */
struct gw_block *gw_ring_read_slot(struct gw_ring *r);
void gw_ring_release(struct gw_ring *r);

size_t gw_ring_used(const struct gw_ring *r);
size_t gw_ring_slots(const struct gw_ring *r);
int gw_ring_data_fd(const struct gw_ring *r);
int gw_ring_space_fd(const struct gw_ring *r);
/* Drain an eventfd after waking on it. */
void gw_ring_clear_fd(int fd);

#endif
