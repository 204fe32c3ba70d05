#include "capture.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <sndfile.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "io/sidecar.h"

#define MAX_FILES 4096

struct gw_capture {
	struct gw_capture_cfg o;
	char dir[4096];
	double rate_hz;
	size_t channels;
	struct gw_sidecar side;
	float *ring;
	size_t ring_frames, head, fill;   /* head: next frame to write */
	SNDFILE *sf;
	char path[4200];                  /* the capture's name once complete */
	char part[4300];                  /* what is written until then: path + ".part" */
	size_t post_left;
	unsigned count, seq, errors;
	double dir_bytes;
	char last_error[GW_ERR_MAX];
};

int gw_capture_new(const struct gw_config *eff, double rate_hz, int channels,
		   struct gw_capture **out, char err[GW_ERR_MAX])
{
	struct gw_capture *c = calloc(1, sizeof *c);

	if (!c) {
		snprintf(err, GW_ERR_MAX, "out of memory");
		return -ENOMEM;
	}
	c->o = eff->capture;
	snprintf(c->dir, sizeof c->dir, "%s", eff->state_directory);
	c->rate_hz = rate_hz;
	c->channels = (size_t)channels;
	gw_config_sidecar(eff, rate_hz, &c->side);
	snprintf(c->side.condition, sizeof c->side.condition, "capture");
	c->ring_frames = (size_t)ceil(c->o.pre_s * rate_hz) + 1;
	c->ring = malloc(c->ring_frames * c->channels * sizeof *c->ring);
	if (!c->ring) {
		snprintf(err, GW_ERR_MAX, "[capture] pre_s %g s at %g Hz x %d channels: out of memory",
			 c->o.pre_s, rate_hz, channels);
		free(c);
		return -ENOMEM;
	}
	/* every page touched now, not by the first pre_s seconds of the hot path (calloc would
	 * leave a large ring's fresh pages untouched) */
	memset(c->ring, 0, c->ring_frames * c->channels * sizeof *c->ring);
	*out = c;
	return 0;
}

/* A capture that could not be written whole (a full disk) is deleted with its sidecar: a
 * truncated file is no evidence, and its blocks are better left to the event log. */
static void fail_capture(struct gw_capture *c, const char *what, const char *why)
{
	char side[4300];

	snprintf(c->last_error, sizeof c->last_error, "%.300s: %s: %s (capture deleted)", c->path,
		 what, why ? why : c->sf ? sf_strerror(c->sf) : "cannot write");
	if (c->sf)
		sf_close(c->sf);
	c->sf = NULL;
	c->post_left = 0;
	unlink(c->part);
	if (gw_sidecar_path_for(c->path, side, sizeof side) == 0)
		unlink(side);
	c->errors++;
}

/* The capture is written as NAME.wav.part and renamed to NAME.wav once it is closed, after
 * its sidecar: a NAME.wav is always whole and has its NAME.json, even after a crash or
 * kill -9 mid-capture (which leaves a .part that the quota deletes in its turn). A stop
 * before post_s has passed keeps the shorter capture: what it holds is still evidence. */
static void finish(struct gw_capture *c)
{
	char side[4300], err[GW_ERR_MAX];
	const int closed = c->sf ? sf_close(c->sf) : -1;

	if (!c->sf)
		return;
	c->sf = NULL;
	c->post_left = 0;
	if (closed != 0) {
		fail_capture(c, "close", sf_error_number(closed));
		return;
	}
	if (gw_sidecar_path_for(c->path, side, sizeof side) < 0) {
		fail_capture(c, "sidecar", strerror(ENAMETOOLONG));
		return;
	}
	if (gw_sidecar_write(side, &c->side, err) < 0) {
		fail_capture(c, "sidecar", err);
		return;
	}
	/* on disk before it gets its name: a power cut must not leave an empty NAME.wav */
	const int fd = open(c->part, O_RDONLY | O_CLOEXEC);

	if (fd < 0 || fsync(fd) < 0) {
		const int e = errno;

		if (fd >= 0)
			close(fd);
		fail_capture(c, "fsync", strerror(e));
		return;
	}
	close(fd);
	if (rename(c->part, c->path) < 0)
		fail_capture(c, "rename", strerror(errno));
}

void gw_capture_free(struct gw_capture *c)
{
	if (!c)
		return;
	finish(c);
	free(c->ring);
	free(c);
}

void gw_capture_frames(struct gw_capture *c, const float *data, size_t frames)
{
	if (c->sf) {
		const size_t n = frames < c->post_left ? frames : c->post_left;

		if (sf_writef_float(c->sf, data, (sf_count_t)n) != (sf_count_t)n) {
			fail_capture(c, "write", NULL);
		} else {
			c->post_left -= n;
			if (!c->post_left)
				finish(c);
		}
	}
	/* only the last ring_frames frames matter */
	if (frames > c->ring_frames) {
		data += (frames - c->ring_frames) * c->channels;
		frames = c->ring_frames;
	}
	while (frames) {
		const size_t room = c->ring_frames - c->head, n = frames < room ? frames : room;

		memcpy(c->ring + c->head * c->channels, data, n * c->channels * sizeof *data);
		c->head = (c->head + n) % c->ring_frames;
		c->fill = c->fill + n > c->ring_frames ? c->ring_frames : c->fill + n;
		data += n * c->channels;
		frames -= n;
	}
}

static int cmp_str(const void *a, const void *b)
{
	return strcmp(*(char *const *)a, *(char *const *)b);
}

/* Delete the oldest captures until need more bytes fit; the bytes left in *used. */
static int make_room(struct gw_capture *c, double need, double *used)
{
	DIR *d = opendir(c->dir);
	char *names[MAX_FILES];
	size_t n = 0;
	struct dirent *e;
	int r = 0;

	*used = 0;
	if (!d)
		return -errno;
	while ((e = readdir(d)) && n < MAX_FILES) {
		struct stat st;
		char p[4400];

		if (strncmp(e->d_name, "capture-", 8) != 0)
			continue;
		snprintf(p, sizeof p, "%s/%s", c->dir, e->d_name);
		if (stat(p, &st) < 0 || !S_ISREG(st.st_mode))
			continue;
		names[n] = strdup(e->d_name);
		if (!names[n])
			break;
		n++;
		*used += (double)st.st_size;
	}
	closedir(d);
	qsort(names, n, sizeof *names, cmp_str);
	for (size_t i = 0; i < n; i++) {
		if (*used + need <= c->o.quota_mb * 1e6)
			break;
		struct stat st;
		char p[4400];

		snprintf(p, sizeof p, "%s/%s", c->dir, names[i]);
		if (stat(p, &st) == 0 && unlink(p) == 0)
			*used -= (double)st.st_size;
	}
	for (size_t i = 0; i < n; i++)
		free(names[i]);
	if (*used + need > c->o.quota_mb * 1e6)
		r = -EDQUOT;
	return r;
}

int gw_capture_trigger(struct gw_capture *c, char *path, size_t size, char err[GW_ERR_MAX])
{
	const size_t post = (size_t)ceil(c->o.post_s * c->rate_hz);
	const double need = (double)(c->fill + post) * (double)c->channels * 4 + 4096;
	SF_INFO info = { .samplerate = (int)lround(c->rate_hz), .channels = (int)c->channels,
			 .format = SF_FORMAT_WAV | SF_FORMAT_FLOAT };
	char stamp[32];
	time_t now = time(NULL);
	struct tm tm;
	double used;
	int r;

	if (c->sf) {
		snprintf(path, size, "%s", c->path);
		return -EBUSY;
	}
	if (need > c->o.quota_mb * 1e6) {
		snprintf(err, GW_ERR_MAX, "a capture of %.1f MB exceeds [capture] quota_mb %g",
			 need / 1e6, c->o.quota_mb);
		return -EDQUOT;
	}
	r = make_room(c, need, &used);
	c->dir_bytes = used;
	if (r < 0) {
		snprintf(err, GW_ERR_MAX, "%.300s: %s", c->dir, r == -EDQUOT ? "captures exceed "
			 "[capture] quota_mb" : strerror(-r));
		return r;
	}
	gmtime_r(&now, &tm);
	strftime(stamp, sizeof stamp, "%Y%m%dT%H%M%SZ", &tm);
	snprintf(c->path, sizeof c->path, "%s/capture-%s-%u.wav", c->dir, stamp, c->seq++);
	snprintf(c->part, sizeof c->part, "%s.part", c->path);
	c->sf = sf_open(c->part, SFM_WRITE, &info);
	if (!c->sf) {
		snprintf(err, GW_ERR_MAX, "%.300s: %s", c->part, sf_strerror(NULL));
		snprintf(c->last_error, sizeof c->last_error, "%s", err);
		unlink(c->part);
		c->errors++;
		return -EIO;
	}
	/* oldest first: the ring's tail, then its head part */
	const size_t start = (c->head + c->ring_frames - c->fill) % c->ring_frames;
	const size_t first = c->fill < c->ring_frames - start ? c->fill : c->ring_frames - start;

	if (sf_writef_float(c->sf, c->ring + start * c->channels, (sf_count_t)first) !=
	    (sf_count_t)first ||
	    sf_writef_float(c->sf, c->ring, (sf_count_t)(c->fill - first)) !=
	    (sf_count_t)(c->fill - first)) {
		fail_capture(c, "pre-trigger samples", NULL);
		snprintf(err, GW_ERR_MAX, "%s", c->last_error);
		return -EIO;
	}
	c->post_left = post;
	if (!post) {
		const unsigned errors = c->errors;

		finish(c);
		if (c->errors != errors) {
			snprintf(err, GW_ERR_MAX, "%s", c->last_error);
			return -EIO;
		}
	}
	c->count++;
	c->dir_bytes += need;
	snprintf(path, size, "%s", c->path);
	return 0;
}

unsigned gw_capture_count(const struct gw_capture *c)
{
	return c->count;
}

double gw_capture_dir_bytes(const struct gw_capture *c)
{
	return c->dir_bytes;
}

unsigned gw_capture_errors(const struct gw_capture *c)
{
	return c->errors;
}

const char *gw_capture_last_error(const struct gw_capture *c)
{
	return c->last_error;
}
