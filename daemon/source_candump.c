/* candump: replay of a can-utils `candump -l` log ([source] path) through the CAN decoder.
 *
 * Every frame of the log goes to the decoder whatever its interface. realtime = true paces
 * the frames by the log's timestamps (as canplayer does), false reads as fast as processing
 * takes the blocks. A line that does not parse stops the replay with FILE:LINE:COLUMN and
 * what was expected (a log is a file the user gave: strict, like the config). At the end the
 * staged partial block is delivered. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "base/file.h"
#include "io/candump.h"
#include "source.h"

/* Frames of one capture follow each other within milliseconds; a larger step ahead is a
 * discontinuity of the log, not a pause to reproduce. */
#define GW_CANDUMP_MAX_STEP_S 1.0

struct candump {
	FILE *f;
	char *line;
	size_t cap;
	unsigned long lineno;
	struct gw_can_decoder *dec;
	bool have_t0;
	double last_log_s;        /* timestamp of the previous frame */
	uint64_t due_ns;          /* when the previous frame was due */
	bool eof;
};

static int candump_open(struct gw_source *s, char err[GW_ERR_MAX])
{
	struct candump *c = calloc(1, sizeof *c);
	int r;

	if (!c)
		return -ENOMEM;
	if (!s->cfg.path[0]) {
		gw_errf(err, "%s: [source] path: required for type = candump (a "
			 "candump -l log)", s->conf_path);
		free(c);
		return -EINVAL;
	}
	r = gw_file_readable(s->cfg.path);
	c->f = r < 0 ? NULL : fopen(s->cfg.path, "re");
	if (!c->f) {
		r = r < 0 ? r : -errno;
		gw_errf(err, "%s: cannot open: %s", s->cfg.path, gw_file_error(r));
		free(c);
		return r;
	}
	r = gw_can_decoder_new(&s->can, &c->dec, err);
	if (r < 0) {
		fclose(c->f);
		free(c);
		return r;
	}
	if (s->rate == 0) { /* fixed at the first open (source.h): a reopen runs beside readers */
		s->rate = s->cfg.rate;
		s->channels = s->cfg.channels;
	}
	/* "(1436509052.249713) can0 ...": the first frame's timestamp dates the stream */
	char first[128], *end = NULL;
	double t = 0;

	if (fgets(first, sizeof first, c->f) && first[0] == '(')
		t = strtod(first + 1, &end);
	if (end && *end == ')' && isfinite(t) && t > 0) {
		s->has_start = true;
		s->start_ms = (int64_t)llround(t * 1000);
		s->start_from = "log timestamp";
	}
	rewind(c->f);
	s->priv = c;
	return 0;
}

static void copy_counters(struct gw_source *s, const struct candump *c)
{
	const struct gw_can_counters *k = gw_can_decoder_counters(c->dec);

	gw_source_stat_set(&s->stats, can.frames, k->frames);
	gw_source_stat_set(&s->stats, can.accel_frames, k->accel_frames);
	gw_source_stat_set(&s->stats, can.tacho_frames, k->tacho_frames);
	gw_source_stat_set(&s->stats, can.lost_frames, k->lost_frames);
	gw_source_stat_set(&s->stats, can.lost_samples, k->lost_samples);
	gw_source_stat_set(&s->stats, can.lost_tacho, k->lost_tacho);
	gw_source_stat_set(&s->stats, can.unknown_ids, k->unknown_ids);
	gw_source_stat_set(&s->stats, can.remote, k->remote);
	gw_source_stat_set(&s->stats, can.malformed, k->malformed);
	gw_source_stat_set(&s->stats, can.error_frames, k->error_frames);
	gw_source_stat_set(&s->stats, can.bus_off, k->bus_off);
	gw_source_stat_set(&s->stats, can.pulses, k->pulses);
	gw_source_stat_set(&s->stats, can.unmatched_pulses, k->unmatched_pulses);
}

static bool take(struct candump *c, struct gw_block *blk, bool flush)
{
	struct gw_can_block_info info;

	if (!gw_can_decoder_take(c->dec, blk->data, flush, &info))
		return false;
	blk->first_frame = info.first_frame;
	blk->n_frames = info.n_frames;
	blk->gap_before = info.gap_before;
	return true;
}

static int candump_read(struct gw_source *s, struct gw_block *blk)
{
	struct candump *c = s->priv;
	int result = 1;

	while (!take(c, blk, false)) {
		struct gw_candump_rec rec;
		const char *what;
		size_t col;
		ssize_t n = getline(&c->line, &c->cap, c->f);
		int r;

		if (n < 0) {
			if (ferror(c->f)) {
				/* fatal, as for replay: a reopen would start the log again */
				gw_errf(s->err, "%s: read error", s->cfg.path);
				result = -EBADMSG;
				break;
			}
			take(c, blk, true);
			result = -ENODATA;
			break;
		}
		c->lineno++;
		r = gw_candump_parse(c->line, &rec, &col, &what);
		if (r == -ENOMSG)
			continue;
		if (r < 0) {
			gw_source_stat_add(&s->stats, bad_lines, 1);
			gw_errf(s->err, "%s:%lu:%zu: expected %s", s->cfg.path,
				 c->lineno, col + 1, what);
			result = -EBADMSG;
			break;
		}
		if (s->cfg.realtime) {
			/* Paced frame to frame, as canplayer does. A step backwards or a jump of
			 * more than GW_CANDUMP_MAX_STEP_S ahead is a discontinuity of the log (a
			 * restart of candump, a corrupted timestamp): counted, not waited for. */
			double step = c->have_t0 ? rec.time_s - c->last_log_s : 0;

			if (!c->have_t0) {
				c->have_t0 = true;
				c->due_ns = gw_now_ns();
			} else if (!(step >= 0 && step <= GW_CANDUMP_MAX_STEP_S)) {
				gw_source_stat_add(&s->stats, time_jumps, 1);
				step = 0;
			}
			c->last_log_s = rec.time_s;
			c->due_ns += (uint64_t)(step * 1e9);
			if (step > 0 && gw_source_wait_until(s, c->due_ns)) {
				result = 0;
				break;
			}
		}
		gw_can_decoder_push(c->dec, &rec.frame, rec.fd);
	}
	copy_counters(s, c);
	return result;
}

static int candump_poll_fds(struct gw_source *s, struct pollfd *fds, int max)
{
	(void)s;
	(void)fds;
	(void)max;
	return 0;
}

static void candump_close(struct gw_source *s)
{
	struct candump *c = s->priv;

	if (!c)
		return;
	fclose(c->f);
	free(c->line);
	gw_can_decoder_free(c->dec);
	free(c);
	s->priv = NULL;
}

const struct gw_source_ops gw_source_candump_ops = {
	.name = "candump",
	.open = candump_open,
	.read = candump_read,
	.poll_fds = candump_poll_fds,
	.close = candump_close,
};
