/* Acquisition drivers: one small table of functions per source type (chrony's refclock
 * drivers), so that the acquisition thread and the tests can swap them.
 *
 * Every driver delivers blocks of interleaved float volts (frames x channels), each with the
 * stream index of its first frame, the monotonic time at which its last sample was in hand,
 * and gap_before when samples were lost before it (xrun, lost CAN frames, reopened device):
 * the processing restarts angle tracking there. Counters are updated by the acquisition
 * thread with relaxed atomics (gw_source_stat_add) and read by the main loop for status. */
#ifndef GW_SOURCE_H
#define GW_SOURCE_H

#include <poll.h>
#include <stdbool.h>
#include <stdint.h>

#include "base/clock.h"
#include "base/err.h"
#include "conf/config.h"
#include "io/can_decode.h"

struct gw_block {
	uint64_t first_frame;     /* stream frame index of data[0] */
	uint32_t n_frames;        /* frames filled (read() accumulates here) */
	uint32_t capacity;        /* frames data can hold */
	uint32_t channels;
	bool gap_before;
	bool end;                 /* end of the stream (replay, candump, max_frames) */
	uint64_t acquired_ns;     /* CLOCK_MONOTONIC when the last sample was in hand */
	float *data;
};

struct gw_source_stats {
	uint64_t frames;          /* delivered */
	uint64_t blocks;
	uint64_t gaps;            /* discontinuities signalled to processing */
	uint64_t lost_frames;     /* frames known to be lost (xrun size, CAN sequence, ...) */
	uint64_t xruns;
	uint64_t reopens;         /* successful reopen after a lost device */
	uint64_t open_failures;   /* failed reopen attempts */
	uint64_t bad_samples;     /* non-finite samples replaced by 0 */
	uint64_t files;           /* replay: files opened */
	uint64_t bad_lines;       /* candump: lines that did not parse */
	uint64_t time_jumps;      /* candump: timestamps backwards or far ahead, not paced */
	uint64_t bad_mtu;         /* can: reads of neither CAN_MTU nor CANFD_MTU bytes */
	struct gw_can_counters can;
};

#define gw_source_stat_add(s, field, n) __atomic_fetch_add(&(s)->field, (n), __ATOMIC_RELAXED)
#define gw_source_stat_set(s, field, v) __atomic_store_n(&(s)->field, (v), __ATOMIC_RELAXED)
#define gw_source_stat_get(s, field) __atomic_load_n(&(s)->field, __ATOMIC_RELAXED)

struct gw_source;

struct gw_source_ops {
	const char *name;
	/* Open with the settings gw_source_init gave s. May fill s->rate and s->channels from
	 * the input (replay) and may replace s->map (a recording's sidecar). Called again by the
	 * acquisition thread to reopen a lost device. 0 or negative errno with a message in
	 * err. Rate and channels are fixed at the first open: the main loop reads them
	 * unlocked while the acquisition thread runs, so a reopen (s->rate is then set) leaves
	 * them alone, and an input that can no longer give them fails the reopen. */
	int (*open)(struct gw_source *s, char err[GW_ERR_MAX]);
	/* Add frames to blk (called again with the same blk until it returns 1).
	 * 1: blk complete; 0: nothing more now, wait on poll_fds (or call again when there are
	 * none); -ENODATA: end of input (blk may hold a last partial block, n_frames > 0);
	 * -EBADMSG: the input cannot go on (a malformed line, a file that cannot be read: a
	 * file is not reopened, that would replay it again), with a message in s->err; other
	 * negative errno: the device is lost, the caller closes and reopens with backoff, with
	 * a message in s->err. */
	int (*read)(struct gw_source *s, struct gw_block *blk);
	/* Descriptors to wait on when read returned 0; returns the count (0: none). */
	int (*poll_fds)(struct gw_source *s, struct pollfd *fds, int max);
	void (*close)(struct gw_source *s);
};

/* A driver works from its own copies of the settings it needs, never from the configuration:
 * the acquisition thread reopens a lost device from them while the main thread may be
 * building a reload's configuration. */
struct gw_source {
	const struct gw_source_ops *ops;
	struct gw_source_cfg cfg;  /* [source] */
	struct gw_can_map can;     /* the can and candump drivers' frame mapping ([can], [tacho]) */
	char conf_path[4096];      /* the configuration file, for messages */
	/* found by open: read them right after it, before the acquisition thread starts;
	 * rate and channels, fixed at the first open (0 before it), also while it runs */
	double rate;               /* Hz */
	int channels;
	struct gw_chanmap map;     /* the configuration's channel map, or (replay) the first
				    * recording's sidecar's: map_from_sidecar */
	bool map_from_sidecar;
	bool integer_samples;      /* replay: the recording holds integers (full_scale_v applies) */
	/* replay, candump: the wall clock of the first frame, and where it came from ("sidecar
	 * start_time", "file time", "log timestamp"); live sources have none (has_start false) */
	bool has_start;
	int64_t start_ms;
	const char *start_from;
	int stop_fd;               /* readable when the daemon stops: pacing waits on it */
	struct gw_source_stats stats;
	char err[GW_ERR_MAX];      /* why read failed */
	void *priv;
};

extern const struct gw_source_ops gw_source_replay_ops;
extern const struct gw_source_ops gw_source_alsa_ops;
extern const struct gw_source_ops gw_source_can_ops;
extern const struct gw_source_ops gw_source_candump_ops;

/* The driver for cfg->source.type. */
const struct gw_source_ops *gw_source_ops_for(enum gw_source_type type);

/* s (zeroed by the caller or not) made ready to open for cfg: its driver, its copies of
 * [source], the CAN mapping, the channel map and the configuration's path; stop_fd -1. */
void gw_source_init(struct gw_source *s, const struct gw_config *cfg);

/* What s reads, for messages: "recording PATH" (the first of the replay's files, whose
 * channel count and sidecar count), "ALSA device 'NAME'", "CAN interface 'NAME'",
 * "candump log PATH". */
void gw_source_describe(const struct gw_source *s, char *out, size_t size);



/* CAN on an already open descriptor that delivers one struct can_frame (CAN_MTU) or
 * canfd_frame (CANFD_MTU) per read, as a CAN_RAW socket does: the tests use a
 * socketpair(AF_UNIX, SOCK_SEQPACKET). Takes ownership of fd. */
int gw_source_can_open_fd(struct gw_source *s, int fd, char err[GW_ERR_MAX]);


/* Wait until the monotonic deadline or until stop_fd is readable; true when stopping. */
bool gw_source_wait_until(const struct gw_source *s, uint64_t deadline_ns);

#endif
