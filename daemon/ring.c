#include "ring.h"

#include <errno.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>
#include <sys/eventfd.h>
#include <unistd.h>

struct gw_ring {
	size_t slots;
	struct gw_block *block;
	float *data;
	/* producer writes head, consumer writes tail; each reads the other's with acquire */
	size_t head __attribute__((aligned(GW_RING_ALIGN)));
	size_t tail __attribute__((aligned(GW_RING_ALIGN)));
	int data_fd, space_fd;
};

/* The members' alignment holds only if the struct is allocated aligned: malloc gives 16
 * bytes, and an object off its type's alignment is undefined behaviour (UBSan's alignment
 * check rejects every member access) that a compiler may use, e.g. for aligned vector
 * stores in the memset. aligned_alloc wants a size that is a multiple of the alignment;
 * sizeof already is one. */
_Static_assert(sizeof(struct gw_ring) % GW_RING_ALIGN == 0, "aligned_alloc size");
_Static_assert(offsetof(struct gw_ring, tail) - offsetof(struct gw_ring, head) >= GW_RING_ALIGN,
	       "head and tail on lines of their own");

int gw_ring_new(size_t slots, uint32_t frames, uint32_t channels, struct gw_ring **out)
{
	struct gw_ring *r;

	if (slots < 2 || frames == 0 || channels == 0)
		return -EINVAL;
	r = aligned_alloc(GW_RING_ALIGN, sizeof *r);
	if (!r)
		return -ENOMEM;
	memset(r, 0, sizeof *r);
	r->slots = slots;
	r->data_fd = r->space_fd = -1;
	r->block = calloc(slots, sizeof *r->block);
	r->data = calloc(slots * frames * channels, sizeof *r->data);
	r->data_fd = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
	r->space_fd = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
	if (!r->block || !r->data || r->data_fd < 0 || r->space_fd < 0) {
		int e = (r->data_fd < 0 || r->space_fd < 0) ? -errno : -ENOMEM;

		gw_ring_free(r);
		return e;
	}
	/* touch every page now: calloc's lazily mapped zero pages would otherwise fault on the
	 * hot path, one per 1024 floats, the first time round the ring */
	memset(r->data, 0, slots * frames * channels * sizeof *r->data);
	for (size_t i = 0; i < slots; i++) {
		r->block[i].data = r->data + i * frames * channels;
		r->block[i].capacity = frames;
		r->block[i].channels = channels;
	}
	*out = r;
	return 0;
}

void gw_ring_free(struct gw_ring *r)
{
	if (!r)
		return;
	if (r->data_fd >= 0)
		close(r->data_fd);
	if (r->space_fd >= 0)
		close(r->space_fd);
	free(r->block);
	free(r->data);
	free(r);
}

static void poke(int fd)
{
	uint64_t one = 1;

	/* EAGAIN only when the counter is about to overflow: the reader is awake anyway */
	if (write(fd, &one, sizeof one) < 0)
		return;
}

void gw_ring_clear_fd(int fd)
{
	uint64_t v;

	if (read(fd, &v, sizeof v) < 0)
		return;
}

struct gw_block *gw_ring_write_slot(struct gw_ring *r)
{
	size_t head = __atomic_load_n(&r->head, __ATOMIC_RELAXED);
	size_t tail = __atomic_load_n(&r->tail, __ATOMIC_ACQUIRE);
	struct gw_block *b;

	if (head - tail >= r->slots)
		return NULL;
	b = &r->block[head % r->slots];
	b->n_frames = 0;
	b->gap_before = false;
	b->end = false;
	b->first_frame = 0;
	b->acquired_ns = 0;
	return b;
}

/* Each side pokes the other's eventfd only when its step may have found the other asleep:
 * a commit into an empty ring, a release from a full one. Every other time the other side
 * is busy and looks at the counters again before it sleeps; a write(2) per block each way
 * was half the system calls of a fast replay. A side's own store and its load of the other's
 * counter are sequentially consistent, which makes this safe (Dekker): of two sides storing
 * and then loading, at least one sees the other's store, so either the sleeper sees the new
 * block (or slot) before it sleeps, or the other sees it was empty (full) and pokes. (A fence
 * between release and relaxed operations would do as well, but TSan does not follow fences.) */
void gw_ring_commit(struct gw_ring *r)
{
	const size_t head = r->head;

	__atomic_store_n(&r->head, head + 1, __ATOMIC_SEQ_CST);
	if (__atomic_load_n(&r->tail, __ATOMIC_SEQ_CST) == head)
		poke(r->data_fd);
}

struct gw_block *gw_ring_read_slot(struct gw_ring *r)
{
	size_t tail = __atomic_load_n(&r->tail, __ATOMIC_RELAXED);
	size_t head = __atomic_load_n(&r->head, __ATOMIC_ACQUIRE);

	return head == tail ? NULL : &r->block[tail % r->slots];
}

void gw_ring_release(struct gw_ring *r)
{
	const size_t tail = r->tail;

	__atomic_store_n(&r->tail, tail + 1, __ATOMIC_SEQ_CST);
	if (__atomic_load_n(&r->head, __ATOMIC_SEQ_CST) - tail == r->slots)
		poke(r->space_fd);
}

size_t gw_ring_used(const struct gw_ring *r)
{
	return __atomic_load_n(&r->head, __ATOMIC_ACQUIRE) -
	       __atomic_load_n(&r->tail, __ATOMIC_ACQUIRE);
}

size_t gw_ring_slots(const struct gw_ring *r)
{
	return r->slots;
}

int gw_ring_data_fd(const struct gw_ring *r)
{
	return r->data_fd;
}

int gw_ring_space_fd(const struct gw_ring *r)
{
	return r->space_fd;
}
