/* The SPSC ring: order and content across threads, full and empty, eventfds, alignment. */
#include <poll.h>
#include <pthread.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "ring.h"

#define N_BLOCKS 20000

static void *producer(void *arg)
{
	struct gw_ring *r = arg;

	for (uint64_t i = 0; i < N_BLOCKS; i++) {
		struct gw_block *b;

		while (!(b = gw_ring_write_slot(r))) {
			struct pollfd p = { .fd = gw_ring_space_fd(r), .events = POLLIN };

			poll(&p, 1, 10);
			gw_ring_clear_fd(p.fd);
		}
		b->first_frame = i;
		b->n_frames = 1;
		b->data[0] = (float)(i % 1000);
		b->data[1] = -(float)(i % 1000);
		b->end = i == N_BLOCKS - 1;
		gw_ring_commit(r);
	}
	return NULL;
}

static void test_threads(void **state)
{
	struct gw_ring *r;
	pthread_t t;
	uint64_t expect = 0;
	bool end = false;

	(void)state;
	assert_int_equal(gw_ring_new(8, 4, 2, &r), 0);
	assert_int_equal(pthread_create(&t, NULL, producer, r), 0);
	while (!end) {
		struct gw_block *b = gw_ring_read_slot(r);

		if (!b) {
			struct pollfd p = { .fd = gw_ring_data_fd(r), .events = POLLIN };

			poll(&p, 1, 10);
			gw_ring_clear_fd(p.fd);
			continue;
		}
		assert_int_equal(b->first_frame, expect);
		assert_float_equal(b->data[0], (float)(expect % 1000), 0);
		assert_float_equal(b->data[1], -(float)(expect % 1000), 0);
		end = b->end;
		expect++;
		gw_ring_release(r);
	}
	pthread_join(t, NULL);
	assert_int_equal(expect, N_BLOCKS);
	assert_int_equal(gw_ring_used(r), 0);
	gw_ring_free(r);
}

static void test_full_empty(void **state)
{
	struct gw_ring *r;
	struct pollfd p;

	(void)state;
	assert_int_equal(gw_ring_new(3, 16, 1, &r), 0);
	assert_null(gw_ring_read_slot(r));
	for (int i = 0; i < 3; i++) {
		struct gw_block *b = gw_ring_write_slot(r);

		assert_non_null(b);
		assert_int_equal(b->capacity, 16);
		assert_int_equal(b->n_frames, 0);
		gw_ring_commit(r);
	}
	assert_null(gw_ring_write_slot(r));
	assert_int_equal(gw_ring_used(r), 3);
	p = (struct pollfd){ .fd = gw_ring_data_fd(r), .events = POLLIN };
	assert_int_equal(poll(&p, 1, 0), 1);
	gw_ring_release(r);
	assert_non_null(gw_ring_write_slot(r));
	assert_int_equal(gw_ring_new(1, 16, 1, &r) < 0, 1);
	gw_ring_free(r);
}

/* The eventfds' contract (ring.h): each side sleeps on its fd only after looking at the ring
 * again, and the other pokes it only at the edges, empty -> not empty and full -> not full.
 * Both sides here sleep as the daemon's do, with a timeout of 2 s that a lost wake-up would
 * run into: none may, over blocks that a 2-slot ring keeps turning between empty and full. */
struct wake_count {
	struct gw_ring *r;
	int timeouts;
};

static int sleep_on(int fd)
{
	struct pollfd p = { .fd = fd, .events = POLLIN };
	const int n = poll(&p, 1, 2000);

	if (n > 0)
		gw_ring_clear_fd(fd);
	return n == 0;
}

static void *edge_producer(void *arg)
{
	struct wake_count *w = arg;

	for (uint64_t i = 0; i < N_BLOCKS; i++) {
		struct gw_block *b;

		while (!(b = gw_ring_write_slot(w->r)))
			w->timeouts += sleep_on(gw_ring_space_fd(w->r));
		b->first_frame = i;
		b->n_frames = 1;
		gw_ring_commit(w->r);
	}
	return NULL;
}

static void test_edge_wakeups(void **state)
{
	struct wake_count w = { 0 };
	pthread_t t;
	uint64_t expect = 0;
	int timeouts = 0;

	(void)state;
	assert_int_equal(gw_ring_new(2, 1, 1, &w.r), 0);
	assert_int_equal(pthread_create(&t, NULL, edge_producer, &w), 0);
	while (expect < N_BLOCKS) {
		struct gw_block *b = gw_ring_read_slot(w.r);

		if (!b) {
			timeouts += sleep_on(gw_ring_data_fd(w.r));
			continue;
		}
		assert_int_equal(b->first_frame, expect);
		expect++;
		gw_ring_release(w.r);
	}
	pthread_join(t, NULL);
	assert_int_equal(timeouts, 0);
	assert_int_equal(w.timeouts, 0);
	gw_ring_free(w.r);
}

/* The contract of ring.h: every ring on a GW_RING_ALIGN boundary (the producer's and the
 * consumer's counters on cache lines of their own). malloc aligns to 16 bytes only, so of
 * a few rings allocated among other blocks, some land off a 64-byte boundary unless the
 * ring asks for the alignment; ASan's and TSan's allocators happen to align this size, so
 * the plain build is the one that tells. */
static void test_aligned(void **state)
{
	struct gw_ring *r[16];

	(void)state;
	for (size_t i = 0; i < 16; i++) {
		assert_int_equal(gw_ring_new(2 + i, 1 + (uint32_t)i, 1, &r[i]), 0);
		assert_int_equal((uintptr_t)r[i] % GW_RING_ALIGN, 0);
	}
	for (size_t i = 0; i < 16; i++)
		gw_ring_free(r[i]);
}

int main(void)
{
	const struct CMUnitTest tests[] = { cmocka_unit_test(test_threads),
					    cmocka_unit_test(test_full_empty),
					    cmocka_unit_test(test_edge_wakeups),
					    cmocka_unit_test(test_aligned) };

	return cmocka_run_group_tests(tests, NULL, NULL);
}
