/* alsa: capture from any PCM name (hw:0, plughw:1,0, a plugin from asoundrc).
 *
 * Interleaved read access at [source] rate, channels and format with period_frames and
 * buffer_frames (ALSA may round them: the values in use are logged by the caller through
 * s->err when they differ). The PCM is non-blocking and waited on through its poll
 * descriptors. An xrun (-EPIPE) or suspend (-ESTRPIPE) is recovered with snd_pcm_recover,
 * counted, and the next block is flagged as a gap (the size of the lost stretch is not known
 * to ALSA, so the stream index stays contiguous). Any other error means the device is lost:
 * the acquisition thread closes and reopens it with backoff, at the rate and channel count
 * of the first open or not at all.
 *
 * Test-only fault injection: GEARWATCHD_TEST_ALSA_FAULT="xrun:N" makes the N-th read after
 * open report -EPIPE (then recovered by the real snd_pcm_recover), "lost:N" -ENODEV; once per
 * process and value. */
#include <alsa/asoundlib.h>
#include <errno.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "io/sample_convert.h"
#include "source.h"

struct alsa {
	snd_pcm_t *pcm;
	void *raw;
	snd_pcm_uframes_t raw_frames;
	size_t frame_bytes;
	bool gap;                 /* flag the next block */
	uint64_t stream_frames;
	unsigned reads;
	unsigned fault_at;
	int fault_err;
};

static void parse_fault(struct alsa *a)
{
	/* a fault fires once per process and value, so that the reopen it causes succeeds */
	static char fired[64];
	const char *f = getenv("GEARWATCHD_TEST_ALSA_FAULT");
	const char *at = f ? strchr(f, ':') : NULL;
	unsigned long n;
	char *end;

	if (!at || strncmp(f, fired, sizeof fired) == 0)
		return;
	snprintf(fired, sizeof fired, "%s", f);
	errno = 0;
	n = strtoul(at + 1, &end, 10);
	if (errno || end == at + 1 || n > UINT_MAX)
		return;
	if (strncmp(f, "xrun:", 5) == 0) {
		a->fault_at = (unsigned)n;
		a->fault_err = -EPIPE;
	} else if (strncmp(f, "lost:", 5) == 0) {
		a->fault_at = (unsigned)n;
		a->fault_err = -ENODEV;
	}
}

static int set_params(struct gw_source *s, struct alsa *a, char err[GW_ERR_MAX])
{
	static const snd_pcm_format_t formats[] = {
		[GW_FMT_S16_LE] = SND_PCM_FORMAT_S16_LE,
		[GW_FMT_S24_3LE] = SND_PCM_FORMAT_S24_3LE,
		[GW_FMT_S32_LE] = SND_PCM_FORMAT_S32_LE,
		[GW_FMT_FLOAT_LE] = SND_PCM_FORMAT_FLOAT_LE,
	};
	const struct gw_source_cfg *c = &s->cfg;
	snd_pcm_hw_params_t *hw;
	snd_pcm_uframes_t period = (snd_pcm_uframes_t)c->period_frames;
	snd_pcm_uframes_t buffer = (snd_pcm_uframes_t)c->buffer_frames;
	/* a reopen asks for what the first open got: rate and channels are fixed (source.h) */
	const bool reopen = s->rate > 0;
	const unsigned rate = reopen ? (unsigned)s->rate : (unsigned)c->rate;
	const int channels = reopen ? s->channels : c->channels;
	const char *what;
	int r;

	snd_pcm_hw_params_alloca(&hw);
	what = "no configuration";
	if ((r = snd_pcm_hw_params_any(a->pcm, hw)) < 0)
		goto fail;
	what = "interleaved read access";
	if ((r = snd_pcm_hw_params_set_access(a->pcm, hw, SND_PCM_ACCESS_RW_INTERLEAVED)) < 0)
		goto fail;
	what = "[source] format";
	if ((r = snd_pcm_hw_params_set_format(a->pcm, hw, formats[c->format])) < 0)
		goto fail;
	what = "[source] channels";
	if ((r = snd_pcm_hw_params_set_channels(a->pcm, hw, (unsigned)channels)) < 0)
		goto fail;
	what = "[source] rate";
	if ((r = snd_pcm_hw_params_set_rate(a->pcm, hw, rate, 0)) < 0)
		goto fail;
	what = "[source] period_frames";
	if ((r = snd_pcm_hw_params_set_period_size_near(a->pcm, hw, &period, NULL)) < 0)
		goto fail;
	what = "[source] buffer_frames";
	if ((r = snd_pcm_hw_params_set_buffer_size_near(a->pcm, hw, &buffer)) < 0)
		goto fail;
	what = "the hardware parameters";
	if ((r = snd_pcm_hw_params(a->pcm, hw)) < 0)
		goto fail;
	a->frame_bytes = gw_sample_bytes(c->format) * (size_t)channels;
	a->raw_frames = period;
	a->raw = malloc(a->raw_frames * a->frame_bytes);
	if (!a->raw)
		return -ENOMEM;
	/* Written at the first open only: the main loop reads them unlocked while this thread
	 * reopens a lost device. set_rate and set_channels are exact (no rounding), so a device
	 * that can no longer give them has failed the reopen above, which the acquisition
	 * thread counts and retries with backoff. */
	if (!reopen) {
		s->rate = rate;
		s->channels = channels;
	}
	return 0;
fail:
	gw_errf(err, "%s: ALSA device '%s' refuses %s (%s %u Hz x %d): %s",
		 s->conf_path, c->device, what, gw_sample_format_name(c->format), rate, channels,
		 snd_strerror(r));
	return r;
}

/* alsa-lib prints its own errors to stderr; ours carry the context instead */
static void quiet(const char *file, int line, const char *function, int err, const char *fmt, ...)
{
	(void)file;
	(void)line;
	(void)function;
	(void)err;
	(void)fmt;
}

static int alsa_open(struct gw_source *s, char err[GW_ERR_MAX])
{
	struct alsa *a = calloc(1, sizeof *a);
	int r;

	if (!a)
		return -ENOMEM;
	snd_lib_error_set_handler(quiet);
	r = snd_pcm_open(&a->pcm, s->cfg.device, SND_PCM_STREAM_CAPTURE, SND_PCM_NONBLOCK);
	if (r < 0) {
		gw_errf(err, "%s: [source] device: cannot open ALSA PCM '%s' for "
			 "capture: %s", s->conf_path, s->cfg.device, snd_strerror(r));
		free(a);
		return r;
	}
	r = set_params(s, a, err);
	if (r == 0)
		r = snd_pcm_prepare(a->pcm);
	if (r < 0) {
		if (!err[0])
			gw_errf(err, "%s: cannot prepare '%s': %s", s->conf_path,
				 s->cfg.device, snd_strerror(r));
		snd_pcm_close(a->pcm);
		free(a->raw);
		free(a);
		return r;
	}
	parse_fault(a);
	s->priv = a;
	return 0;
}

static int alsa_read(struct gw_source *s, struct gw_block *blk)
{
	struct alsa *a = s->priv;
	const size_t ch = (size_t)s->channels;

	if (blk->n_frames == 0) {
		blk->first_frame = a->stream_frames;
		if (a->gap) {
			blk->gap_before = true;
			a->gap = false;
		}
	}
	while (blk->n_frames < blk->capacity) {
		snd_pcm_uframes_t want = blk->capacity - blk->n_frames;
		snd_pcm_sframes_t got;

		if (want > a->raw_frames)
			want = a->raw_frames;
		a->reads++;
		if (a->fault_at && a->reads == a->fault_at)
			got = a->fault_err;
		else
			got = snd_pcm_readi(a->pcm, a->raw, want);
		if (got == -EAGAIN)
			return 0;
		if (got == -EPIPE || got == -ESTRPIPE) {
			int r = snd_pcm_recover(a->pcm, (int)got, 1);

			if (r < 0) {
				gw_errf(s->err, "ALSA '%s': cannot recover from %s: %s",
					 s->cfg.device, got == -EPIPE ? "overrun" : "suspend",
					 snd_strerror(r));
				return r;
			}
			gw_source_stat_add(&s->stats, xruns, 1);
			if (blk->n_frames) {
				a->gap = true;
				return 1; /* the samples before the xrun leave as a short block */
			}
			blk->gap_before = true;
			continue;
		}
		if (got < 0) {
			gw_errf(s->err, "ALSA '%s': capture failed: %s",
				 s->cfg.device, snd_strerror((int)got));
			return (int)got;
		}
		size_t bad = gw_sample_to_float(s->cfg.format, a->raw, (size_t)got * ch,
						(float)s->cfg.full_scale_v,
						blk->data + (size_t)blk->n_frames * ch);

		if (bad)
			gw_source_stat_add(&s->stats, bad_samples, bad);
		blk->n_frames += (uint32_t)got;
		a->stream_frames += (uint64_t)got;
	}
	return 1;
}

static int alsa_poll_fds(struct gw_source *s, struct pollfd *fds, int max)
{
	struct alsa *a = s->priv;
	int n = snd_pcm_poll_descriptors(a->pcm, fds, (unsigned)max);

	return n < 0 ? 0 : n;
}

static void alsa_close(struct gw_source *s)
{
	struct alsa *a = s->priv;

	if (!a)
		return;
	snd_pcm_close(a->pcm);
	free(a->raw);
	free(a);
	s->priv = NULL;
}

const struct gw_source_ops gw_source_alsa_ops = {
	.name = "alsa",
	.open = alsa_open,
	.read = alsa_read,
	.poll_fds = alsa_poll_fds,
	.close = alsa_close,
};
