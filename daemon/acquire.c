#define _GNU_SOURCE /* pthread_setname_np */
#include "acquire.h"

#include <errno.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include "log.h"

#define MAX_POLL_FDS 16
#define BACKOFF_MIN_NS 500000000ull
#define BACKOFF_MAX_NS 30000000000ull

struct gw_acquire {
	struct gw_source *src;
	struct gw_ring *ring;
	bool lossless;
	uint64_t max_frames;
	int stop_fd;
	pthread_t thread;
	struct gw_block scratch;
	bool stop;                    /* atomic: set with stop_fd, read without a syscall */
	uint64_t dropped_blocks;      /* atomic */
	bool lost;                    /* atomic */
	char error[GW_ERR_MAX];
	bool failed;                  /* written before the end block is committed */
};

static bool stopping(const struct gw_acquire *a)
{
	return __atomic_load_n(&a->stop, __ATOMIC_ACQUIRE);
}

/* Wait for a free slot (end block, lossless mode); NULL when stopping. */
static struct gw_block *wait_slot(struct gw_acquire *a)
{
	struct gw_block *b;

	while (!(b = gw_ring_write_slot(a->ring))) {
		struct pollfd p[2] = { { .fd = a->stop_fd, .events = POLLIN },
				       { .fd = gw_ring_space_fd(a->ring), .events = POLLIN } };

		if (poll(p, 2, 1000) > 0) {
			if (p[0].revents)
				return NULL;
			gw_ring_clear_fd(p[1].fd);
		}
	}
	return b;
}

static void push_end(struct gw_acquire *a, struct gw_block *partial, uint64_t base)
{
	struct gw_block *b = partial;

	if (!b || b == &a->scratch) {
		b = wait_slot(a);
		if (!b)
			return;
		b->n_frames = 0;
		b->first_frame = 0;
	} else {
		b->first_frame += base;
	}
	b->end = true;
	b->acquired_ns = gw_now_ns();
	gw_ring_commit(a->ring);
}

/* Close the lost source and reopen it with backoff; false when stopping. The journal hears of
 * the loss, of failed attempts while the backoff grows and then once per maximal wait (a
 * device unplugged for a day gives one line in 30 s), and of the recovery. */
static bool reopen(struct gw_acquire *a)
{
	struct gw_source *s = a->src;
	const uint64_t lost_ns = gw_now_ns();
	uint64_t backoff = BACKOFF_MIN_NS;
	unsigned attempts = 0;
	char err[GW_ERR_MAX];

	__atomic_store_n(&a->lost, true, __ATOMIC_RELAXED);
	gw_log(LOG_ERR, "%s source lost: %s; reopening", s->ops->name, s->err);
	s->ops->close(s);
	for (;;) {
		if (gw_source_wait_until(s, gw_now_ns() + backoff))
			return false;
		err[0] = '\0';
		attempts++;
		if (s->ops->open(s, err) == 0)
			break;
		gw_source_stat_add(&s->stats, open_failures, 1);
		memcpy(s->err, err, sizeof err);
		gw_log(LOG_WARNING, "%s source: reopen %u failed: %s (next in %.1f s)", s->ops->name,
		       attempts, err, (double)(backoff * 2 > BACKOFF_MAX_NS ? BACKOFF_MAX_NS
									: backoff * 2) * 1e-9);
		backoff = backoff * 2 > BACKOFF_MAX_NS ? BACKOFF_MAX_NS : backoff * 2;
	}
	gw_source_stat_add(&s->stats, reopens, 1);
	__atomic_store_n(&a->lost, false, __ATOMIC_RELAXED);
	gw_log(LOG_NOTICE, "%s source reopened after %u attempt(s), %.1f s without data",
	       s->ops->name, attempts, (double)(gw_now_ns() - lost_ns) * 1e-9);
	return true;
}

static void *run(void *arg)
{
	struct gw_acquire *a = arg;
	struct gw_source *s = a->src;
	struct gw_block *b = NULL;
	bool gap = false;
	uint64_t base = 0;        /* stream index where the current open of the source started */
	uint64_t end_frame = 0;   /* stream index after the last delivered frame */

	/* for ps -L, top -H, gdb and sanitizer reports; a name is only a help */
	(void)pthread_setname_np(pthread_self(), "gw-acquire");
	while (!stopping(a)) {
		if (!b) {
			b = gw_ring_write_slot(a->ring);
			if (!b && a->lossless) {
				b = wait_slot(a);
				if (!b)
					break;
			}
			if (!b) {
				b = &a->scratch;
				b->n_frames = 0;
				b->gap_before = false;
				b->end = false;
			}
		}
		int r = s->ops->read(s, b);

		if (r == 0) {
			struct pollfd p[MAX_POLL_FDS + 1];
			int n = s->ops->poll_fds(s, p + 1, MAX_POLL_FDS);

			if (n > 0) {
				p[0] = (struct pollfd){ .fd = a->stop_fd, .events = POLLIN };
				poll(p, (nfds_t)n + 1, 1000);
			}
			continue;
		}
		if (r == 1 || (r == -ENODATA && b->n_frames)) {
			bool last = r == -ENODATA;

			b->first_frame += base;
			if (a->max_frames && b->first_frame + b->n_frames >= a->max_frames) {
				b->n_frames = b->first_frame >= a->max_frames
						      ? 0 : (uint32_t)(a->max_frames - b->first_frame);
				last = true;
			}
			b->acquired_ns = gw_now_ns();
			end_frame = b->first_frame + b->n_frames;
			if (b == &a->scratch) {
				__atomic_fetch_add(&a->dropped_blocks, 1, __ATOMIC_RELAXED);
				gw_source_stat_add(&s->stats, lost_frames, b->n_frames);
				gap = true;
				if (last) {
					push_end(a, NULL, 0);
					break;
				}
				b = NULL;
				continue;
			}
			if (gap || b->gap_before) {
				b->gap_before = true;
				gw_source_stat_add(&s->stats, gaps, 1);
				gap = false;
			}
			gw_source_stat_add(&s->stats, frames, b->n_frames);
			gw_source_stat_add(&s->stats, blocks, 1);
			b->end = last;
			gw_ring_commit(a->ring);
			b = NULL;
			if (last)
				break;
			continue;
		}
		if (r == -ENODATA) {
			b->first_frame = 0;
			push_end(a, b == &a->scratch ? NULL : b, 0);
			break;
		}
		if (r == -EBADMSG) {
			memcpy(a->error, s->err, sizeof a->error);
			__atomic_store_n(&a->failed, true, __ATOMIC_RELEASE);
			b->n_frames = 0;
			b->first_frame = 0;
			push_end(a, b == &a->scratch ? NULL : b, 0);
			break;
		}
		/* the device is lost: the partial block goes, the stream continues after it */
		if (b->n_frames)
			gw_source_stat_add(&s->stats, lost_frames, b->n_frames);
		b->n_frames = 0;
		if (!reopen(a))
			break;
		base = end_frame;
		gap = true;
	}
	return NULL;
}

int gw_acquire_start(struct gw_source *src, struct gw_ring *ring, bool lossless,
		     uint64_t max_frames, struct gw_acquire **out)
{
	struct gw_acquire *a = calloc(1, sizeof *a);
	int r;

	if (!a)
		return -ENOMEM;
	a->src = src;
	a->ring = ring;
	a->lossless = lossless;
	a->max_frames = max_frames;
	a->stop_fd = eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
	if (a->stop_fd < 0) {
		r = -errno;
		free(a);
		return r;
	}
	/* the scratch block has the shape of a ring slot */
	struct gw_block *probe = gw_ring_write_slot(ring);

	a->scratch.capacity = probe ? probe->capacity : (uint32_t)src->cfg.block_frames;
	a->scratch.channels = probe ? probe->channels : (uint32_t)src->channels;
	a->scratch.data = calloc((size_t)a->scratch.capacity * a->scratch.channels, sizeof(float));
	if (!a->scratch.data) {
		close(a->stop_fd);
		free(a);
		return -ENOMEM;
	}
	src->stop_fd = a->stop_fd;
	r = pthread_create(&a->thread, NULL, run, a);
	if (r) {
		free(a->scratch.data);
		close(a->stop_fd);
		free(a);
		return -r;
	}
	*out = a;
	return 0;
}

void gw_acquire_stop(struct gw_acquire *a)
{
	uint64_t one = 1;

	if (!a)
		return;
	__atomic_store_n(&a->stop, true, __ATOMIC_RELEASE);
	if (write(a->stop_fd, &one, sizeof one) < 0) {
		/* cannot happen on a fresh eventfd; join anyway, the thread polls with timeouts */
	}
	pthread_join(a->thread, NULL);
	a->src->stop_fd = -1;
	close(a->stop_fd);
	free(a->scratch.data);
	free(a);
}

uint64_t gw_acquire_dropped_blocks(const struct gw_acquire *a)
{
	return __atomic_load_n(&a->dropped_blocks, __ATOMIC_RELAXED);
}

const char *gw_acquire_error(const struct gw_acquire *a)
{
	return __atomic_load_n(&a->failed, __ATOMIC_ACQUIRE) ? a->error : NULL;
}

bool gw_acquire_device_lost(const struct gw_acquire *a)
{
	return __atomic_load_n(&a->lost, __ATOMIC_RELAXED);
}
