/* replay: recordings libsndfile reads (WAV, RF64, FLAC, ...), one after the other.
 *
 * [source] path lists the files separated by blanks; they must share rate and channel count
 * and are taken as one contiguous stream. The channel map comes from the first file's
 * sidecar JSON (rec.wav -> rec.json) when channel_map = auto and one exists, or = sidecar
 * (then required); otherwise from [sensor.*] and [tacho]. Integer files are read as +/-1.0
 * at full scale times full_scale_v (so a clipping sensor is seen as one); float files as
 * volts. realtime = true paces the blocks
 * at the file's rate from the first read; false delivers them as fast as processing takes
 * them. */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "io/recording.h"
#include "source.h"

#define MAX_FILES 256

struct replay {
	char *paths;              /* the path list, split in place */
	char *file[MAX_FILES];
	size_t n_files, cur;
	struct gw_recording *rec;
	uint64_t stream_frames;   /* frames delivered so far */
	uint64_t t0_ns;           /* pacing origin */
};

static void close_file(struct replay *r)
{
	gw_recording_close(r->rec);
	r->rec = NULL;
}

static int open_file(struct gw_source *s, struct replay *r, size_t i, char err[GW_ERR_MAX])
{
	const struct gw_recording_info *in;
	int e = gw_recording_open(r->file[i], s->cfg.full_scale_v, &r->rec, err);

	if (e < 0)
		return e;
	in = gw_recording_info(r->rec);
	if (i == 0 && s->rate == 0) { /* fixed at the first open (source.h) */
		s->rate = in->rate_hz;
		s->channels = in->channels;
	} else if (in->rate_hz != (int)s->rate || in->channels != s->channels) {
		gw_errf(err, "%s: %d Hz, %d channels; expected %g Hz, %d channels as %s",
			 r->file[i], in->rate_hz, in->channels, s->rate, s->channels, r->file[0]);
		close_file(r);
		return -EINVAL;
	}
	if (in->channels > GW_MAX_STREAM_CHANNELS) {
		gw_errf(err, "%s: %d channels, at most %d", r->file[i], in->channels,
			 GW_MAX_STREAM_CHANNELS);
		close_file(r);
		return -EINVAL;
	}
	gw_source_stat_add(&s->stats, files, 1);
	return 0;
}

static int replay_open(struct gw_source *s, char err[GW_ERR_MAX])
{
	struct replay *r = calloc(1, sizeof *r);
	int e;

	if (!r)
		return -ENOMEM;
	r->paths = strdup(s->cfg.path);
	if (!r->paths) {
		free(r);
		return -ENOMEM;
	}
	for (char *save = NULL, *tok = strtok_r(r->paths, " \t", &save); tok;
	     tok = strtok_r(NULL, " \t", &save)) {
		if (r->n_files == MAX_FILES) {
			gw_errf(err, "%s: [source] path: more than %d files",
				 s->conf_path, MAX_FILES);
			e = -E2BIG;
			goto fail;
		}
		r->file[r->n_files++] = tok;
	}
	if (r->n_files == 0) {
		gw_errf(err, "%s: [source] path: required for type = replay (one or "
			 "more recordings separated by blanks)", s->conf_path);
		e = -EINVAL;
		goto fail;
	}
	/* strict at start-up: every file must open and match the first */
	for (size_t j = 0; j < r->n_files; j++) {
		e = open_file(s, r, j, err);
		if (e < 0)
			goto fail;
		close_file(r);
	}
	gw_source_stat_set(&s->stats, files, 0);
	e = open_file(s, r, 0, err);
	if (e < 0)
		goto fail;
	e = gw_recording_map(r->rec, s->cfg.channel_map, &s->map, err);
	if (e < 0)
		goto fail;
	s->map_from_sidecar = gw_recording_info(r->rec)->sidecar[0] != '\0';
	e = gw_recording_start_ms(r->rec, &s->start_ms, &s->start_from, err);
	if (e < 0)
		goto fail;
	s->has_start = true;
	/* integer files have a full scale (full_scale_v), float files none: the diagnosis'
	 * clipping check needs to know which */
	s->integer_samples = !gw_recording_info(r->rec)->is_float;
	s->priv = r;
	return 0;
fail:
	close_file(r);
	free(r->paths);
	free(r);
	return e;
}

static int replay_read(struct gw_source *s, struct gw_block *blk)
{
	struct replay *r = s->priv;
	const int ch = s->channels;

	if (blk->n_frames == 0)
		blk->first_frame = r->stream_frames;
	while (blk->n_frames < blk->capacity) {
		float *dst = blk->data + (size_t)blk->n_frames * (size_t)ch;
		uint64_t bad = 0;
		int64_t got = r->rec ? gw_recording_read(r->rec, dst, blk->capacity - blk->n_frames,
							 &bad, s->err) : 0;

		if (bad)
			gw_source_stat_add(&s->stats, bad_samples, bad);
		if (got > 0) {
			blk->n_frames += (uint32_t)got;
			r->stream_frames += (uint64_t)got;
			continue;
		}
		/* a file does not come back like a device: reopening would replay it again */
		if (got < 0)
			return -EBADMSG;
		close_file(r);
		if (r->cur + 1 >= r->n_files)
			return -ENODATA;
		r->cur++;
		if (open_file(s, r, r->cur, s->err) < 0)
			return -EBADMSG;
	}
	if (s->cfg.realtime) {
		uint64_t due;

		if (!r->t0_ns)
			r->t0_ns = gw_now_ns();
		due = r->t0_ns + (uint64_t)((double)(blk->first_frame + blk->n_frames) / s->rate * 1e9);
		if (gw_source_wait_until(s, due))
			return 0; /* stopping: the thread sees stop_fd */
	}
	return 1;
}

static int replay_poll_fds(struct gw_source *s, struct pollfd *fds, int max)
{
	(void)s;
	(void)fds;
	(void)max;
	return 0;
}

static void replay_close(struct gw_source *s)
{
	struct replay *r = s->priv;

	if (!r)
		return;
	close_file(r);
	free(r->paths);
	free(r);
	s->priv = NULL;
}

const struct gw_source_ops gw_source_replay_ops = {
	.name = "replay",
	.open = replay_open,
	.read = replay_read,
	.poll_fds = replay_poll_fds,
	.close = replay_close,
};
