/* replay: recordings libsndfile reads (WAV, RF64, FLAC, ...), one after the other.
 *
 * [source] path lists the files separated by blanks; they must share rate and channel count
 * and are taken as one contiguous stream. The channel map comes from the first file's
 * sidecar JSON (rec.wav -> rec.json) when channel_map = auto and one exists, or = sidecar
 * (then required); otherwise from [sensor.*] and [tacho]. Integer files are read as +/-1.0
 * at full scale times full_scale_v; float files as volts. realtime = true paces the blocks
 * at the file's rate from the first read; false delivers them as fast as processing takes
 * them. */
#include <errno.h>
#include <math.h>
#include <sndfile.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sidecar.h"
#include "source.h"

#define MAX_FILES 256

struct replay {
	char *paths;              /* the path list, split in place */
	char *file[MAX_FILES];
	size_t n_files, cur;
	SNDFILE *sf;
	float gain;               /* full_scale_v for integer files, 1 for float */
	uint64_t stream_frames;   /* frames delivered so far */
	uint64_t t0_ns;           /* pacing origin */
};

static bool is_float(int format)
{
	int sub = format & SF_FORMAT_SUBMASK;

	return sub == SF_FORMAT_FLOAT || sub == SF_FORMAT_DOUBLE;
}

static int open_file(struct gw_source *s, struct replay *r, size_t i, char err[GW_ERR_MAX])
{
	SF_INFO info = { 0 };

	r->sf = sf_open(r->file[i], SFM_READ, &info);
	if (!r->sf) {
		gw_errf(err, "%s: cannot read as a recording: %s", r->file[i],
			 sf_strerror(NULL));
		return -EINVAL;
	}
	if (i == 0) {
		s->rate = info.samplerate;
		s->channels = info.channels;
	} else if (info.samplerate != (int)s->rate || info.channels != s->channels) {
		gw_errf(err, "%s: %d Hz, %d channels; expected %g Hz, %d channels as %s",
			 r->file[i], info.samplerate, info.channels, s->rate, s->channels, r->file[0]);
		sf_close(r->sf);
		r->sf = NULL;
		return -EINVAL;
	}
	if (info.channels > GW_MAX_STREAM_CHANNELS) {
		gw_errf(err, "%s: %d channels, at most %d", r->file[i], info.channels,
			 GW_MAX_STREAM_CHANNELS);
		sf_close(r->sf);
		r->sf = NULL;
		return -EINVAL;
	}
	r->gain = is_float(info.format) ? 1.0f : (float)s->cfg.source.full_scale_v;
	gw_source_stat_add(&s->stats, files, 1);
	return 0;
}

static int channel_map(struct gw_source *s, const char *first, char err[GW_ERR_MAX])
{
	char side[4096];
	struct gw_sidecar *sc;
	int r;

	if (s->cfg.source.channel_map == GW_MAP_CONFIG)
		return 0;
	if (gw_sidecar_path_for(first, side, sizeof side) < 0) {
		gw_errf(err, "%s: path too long for its sidecar", first);
		return -ENAMETOOLONG;
	}
	sc = malloc(sizeof *sc);
	if (!sc)
		return -ENOMEM;
	r = gw_sidecar_read(side, sc, err);
	if (r == -ENOENT && s->cfg.source.channel_map == GW_MAP_AUTO) {
		r = 0;
		err[0] = '\0';
		goto out;
	}
	if (r < 0)
		goto out;
	if (fabs(sc->rate - s->rate) > 1e-6 * s->rate) {
		gw_errf(err, "%s: rate %g Hz but %s is at %g Hz", side, sc->rate, first,
			 s->rate);
		r = -EINVAL;
		goto out;
	}
	if ((int)sc->n_channels != s->channels) {
		gw_errf(err, "%s: %zu channels but %s has %d", side, sc->n_channels,
			 first, s->channels);
		r = -EINVAL;
		goto out;
	}
	r = gw_sidecar_apply(sc, &s->cfg, err);
out:
	free(sc);
	return r;
}

static int replay_open(struct gw_source *s, char err[GW_ERR_MAX])
{
	struct replay *r = calloc(1, sizeof *r);
	int e;

	if (!r)
		return -ENOMEM;
	r->paths = strdup(s->cfg.source.path);
	if (!r->paths) {
		free(r);
		return -ENOMEM;
	}
	for (char *save = NULL, *tok = strtok_r(r->paths, " \t", &save); tok;
	     tok = strtok_r(NULL, " \t", &save)) {
		if (r->n_files == MAX_FILES) {
			gw_errf(err, "%s: [source] path: more than %d files",
				 s->cfg.path, MAX_FILES);
			e = -E2BIG;
			goto fail;
		}
		r->file[r->n_files++] = tok;
	}
	if (r->n_files == 0) {
		gw_errf(err, "%s: [source] path: required for type = replay (one or "
			 "more recordings separated by blanks)", s->cfg.path);
		e = -EINVAL;
		goto fail;
	}
	/* strict at start-up: every file must open and match the first */
	for (size_t j = 0; j < r->n_files; j++) {
		e = open_file(s, r, j, err);
		if (e < 0)
			goto fail;
		sf_close(r->sf);
		r->sf = NULL;
	}
	gw_source_stat_set(&s->stats, files, 0);
	e = channel_map(s, r->file[0], err);
	if (e < 0)
		goto fail;
	e = open_file(s, r, 0, err);
	if (e < 0)
		goto fail;
	s->priv = r;
	return 0;
fail:
	if (r->sf)
		sf_close(r->sf);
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
		sf_count_t want = blk->capacity - blk->n_frames;
		sf_count_t got = r->sf ? sf_readf_float(r->sf, dst, want) : 0;

		if (got > 0) {
			for (size_t i = 0; i < (size_t)got * (size_t)ch; i++) {
				if (!isfinite(dst[i])) {
					dst[i] = 0;
					gw_source_stat_add(&s->stats, bad_samples, 1);
				}
				dst[i] *= r->gain;
			}
			blk->n_frames += (uint32_t)got;
			r->stream_frames += (uint64_t)got;
			continue;
		}
		if (r->sf && sf_error(r->sf)) {
			gw_errf(s->err, "%s: read error: %s", r->file[r->cur],
				 sf_strerror(r->sf));
			return -EIO;
		}
		if (r->sf)
			sf_close(r->sf);
		r->sf = NULL;
		if (r->cur + 1 >= r->n_files)
			return -ENODATA;
		r->cur++;
		if (open_file(s, r, r->cur, s->err) < 0)
			return -EBADMSG;
	}
	if (s->cfg.source.realtime) {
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
	if (r->sf)
		sf_close(r->sf);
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
