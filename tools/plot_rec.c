#include "plot_rec.h"

#include <errno.h>
#include <math.h>
#include <sndfile.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "sidecar.h"

#define READ_FRAMES 4096

static bool is_float(int format)
{
	int sub = format & SF_FORMAT_SUBMASK;

	return sub == SF_FORMAT_FLOAT || sub == SF_FORMAT_DOUBLE;
}

int gw_rec_open(const char *path, const char *config, struct gw_rec *r)
{
	char side[4096], err[GW_ERR_MAX];
	struct gw_sidecar *sc = NULL;
	SF_INFO info = { 0 };
	int st;

	memset(r, 0, sizeof *r);
	st = gw_cli_load_config(config, &r->cfg);
	if (st)
		return st;
	snprintf(r->path, sizeof r->path, "%s", path);
	r->sf = sf_open(path, SFM_READ, &info);
	if (!r->sf) {
		fprintf(stderr, "%s: cannot read as a recording: %s\n", path, sf_strerror(NULL));
		return 1;
	}
	r->rate_hz = info.samplerate;
	r->channels = info.channels;
	r->frames = info.frames;
	r->gain = is_float(info.format) ? 1.0f : (float)r->cfg.source.full_scale_v;
	if (gw_sidecar_path_for(path, side, sizeof side) < 0)
		return 0;
	sc = calloc(1, sizeof *sc);
	if (!sc) {
		gw_rec_close(r);
		return 1;
	}
	st = gw_sidecar_read(side, sc, err);
	if (st == -ENOENT) {
		st = 0;
		goto out;
	}
	if (st < 0 || gw_sidecar_apply(sc, &r->cfg, err) < 0) {
		fprintf(stderr, "%s\n", err);
		gw_rec_close(r);
		st = 1;
		goto out;
	}
	r->has_sidecar = true;
	snprintf(r->condition, sizeof r->condition, "%s", sc->condition);
out:
	free(sc);
	return st;
}

void gw_rec_close(struct gw_rec *r)
{
	if (r->sf)
		sf_close(r->sf);
	r->sf = NULL;
}

int64_t gw_rec_read(struct gw_rec *r, float *buf, int64_t n)
{
	sf_count_t got = sf_readf_float(r->sf, buf, n);

	if (got > 0 && r->gain != 1.0f)
		for (sf_count_t i = 0; i < got * r->channels; i++)
			buf[i] *= r->gain;
	return got;
}

int gw_rec_seek(struct gw_rec *r, int64_t frame)
{
	return sf_seek(r->sf, frame, SEEK_SET) < 0 ? -EINVAL : 0;
}

int gw_rec_sensor(const struct gw_rec *r, const char *name, const char *who)
{
	if (r->cfg.n_sensors == 0) {
		fprintf(stderr, "%s: %s: no accelerometer (neither its sidecar nor %s names one)\n",
			who, r->path, r->cfg.path);
		return -ENOENT;
	}
	if (!name)
		return 0;
	for (size_t i = 0; i < r->cfg.n_sensors; i++)
		if (strcmp(r->cfg.sensor[i].name, name) == 0)
			return (int)i;
	fprintf(stderr, "%s: %s has no sensor '%s'; it has:", who, r->path, name);
	for (size_t i = 0; i < r->cfg.n_sensors; i++)
		fprintf(stderr, " %s", r->cfg.sensor[i].name);
	fputc('\n', stderr);
	return -ENOENT;
}

int gw_rec_analyse(struct gw_rec *r, const struct gw_analysis_opts *opts, const char *who)
{
	struct gw_analysis *a = NULL;
	float *buf = NULL;
	int st = 1, e;

	e = gw_analysis_new(&r->cfg, r->rate_hz, opts, &a);
	if (e < 0) {
		fprintf(stderr, "%s: %s: the analysis refuses %s at %g Hz (%s)\n", who, r->path,
			r->cfg.path, r->rate_hz, e == -ENOMEM ? "out of memory" :
			"check [analysis], the sensors and the tacho");
		return 1;
	}
	buf = malloc(sizeof *buf * READ_FRAMES * (size_t)r->channels);
	if (!buf || gw_rec_seek(r, 0) < 0)
		goto out;
	for (;;) {
		int64_t n = gw_rec_read(r, buf, READ_FRAMES);

		if (n <= 0)
			break;
		e = gw_analysis_push(a, buf, (size_t)n, (size_t)r->channels);
		if (e < 0) {
			fprintf(stderr, "%s: %s: %d channels do not cover the configured channels of "
				"%s\n", who, r->path, r->channels, r->cfg.path);
			goto out;
		}
	}
	gw_analysis_flush(a);
	st = 0;
out:
	free(buf);
	gw_analysis_free(a);
	return st;
}

static void on_block(const struct gw_analysis_result *res, void *user)
{
	struct gw_rec_spectrum *s = user;
	const struct gw_accel_result *acc = NULL;

	for (size_t i = 0; i < res->n_accel; i++)
		if (strcmp(res->accel[i].name, s->sensor) == 0)
			acc = &res->accel[i];
	if (!acc)
		return;
	if (s->blocks == 0) {
		s->n_bins = acc->n_order_bins;
		s->order_step = res->order_step;
		s->n_freq = acc->n_freq_bins;
		s->freq_step_hz = acc->freq_step_hz;
		s->ref = res->ref;
		s->ref_per_carrier = res->ref_revs > 0 ? res->carrier_revs / res->ref_revs : 1;
		s->power = calloc(s->n_bins + 1, sizeof *s->power);
		s->fpower = calloc(s->n_freq + 1, sizeof *s->fpower);
	}
	/* every block of one analysis has the same length; a mismatch would be a bug there */
	if (!s->power || !s->fpower || acc->n_order_bins != s->n_bins || acc->n_freq_bins != s->n_freq)
		return;
	for (size_t i = 0; i < s->n_bins; i++)
		s->power[i] += acc->order_amp[i] * acc->order_amp[i];
	for (size_t i = 0; i < s->n_freq; i++)
		s->fpower[i] += acc->freq_amp[i] * acc->freq_amp[i];
	s->rpm_sum += res->rpm_mean;
	if (acc->has_tsa) {
		s->tsa_sum += acc->gear.tsa_rms;
		s->tsa_blocks++;
	}
	s->blocks++;
}

int gw_rec_spectrum(struct gw_rec *r, const char *sensor, const struct gw_analysis_opts *opts,
		    struct gw_rec_spectrum *s, const char *who)
{
	struct gw_analysis_opts o;
	int idx = gw_rec_sensor(r, sensor, who), st;

	memset(s, 0, sizeof *s);
	if (idx < 0)
		return 2;
	s->sensor = r->cfg.sensor[idx].name;
	if (opts)
		o = *opts;
	else
		gw_analysis_opts_default(&o, &r->cfg);
	o.on_result = on_block;
	o.on_map = NULL;
	o.user = s;
	st = gw_rec_analyse(r, &o, who);
	if (st)
		return st;
	if (s->blocks == 0 || !s->power || !s->fpower) {
		fprintf(stderr, "%s: %s: no complete analysis block (%.1f s at %g Hz; a block is %g "
			"carrier revolutions, and the tacho must lock)\n", who, r->path,
			(double)r->frames / r->rate_hz, r->rate_hz, o.block_carrier_revs);
		return 1;
	}
	s->amp = s->power;
	s->freq_amp = s->fpower;
	for (size_t i = 0; i < s->n_bins; i++)
		s->amp[i] = sqrt(s->power[i] / (double)s->blocks);
	for (size_t i = 0; i < s->n_freq; i++)
		s->freq_amp[i] = sqrt(s->fpower[i] / (double)s->blocks);
	s->rpm_mean = s->rpm_sum / (double)s->blocks;
	s->tsa_rms = s->tsa_blocks ? s->tsa_sum / (double)s->tsa_blocks : 0;
	/* the analysis' own default: 200 carrier orders (analysis.h) */
	s->max_order = o.max_order > 0 ? o.max_order : 200 * s->ref_per_carrier;
	if (s->max_order > (double)(s->n_bins - 1) * s->order_step)
		s->max_order = (double)(s->n_bins - 1) * s->order_step;
	s->n_mesh = o.n_mesh_harmonics;
	s->n_sb = o.n_sidebands;
	gw_metrics_families(&r->cfg.gearbox, s->amp, s->n_bins, 1.0 / s->order_step,
			    s->ref_per_carrier, s->n_mesh, s->n_sb, s->tsa_rms > 0 ? s->tsa_rms : 1,
			    s->mesh_amp, s->fam);
	return 0;
}

void gw_rec_spectrum_free(struct gw_rec_spectrum *s)
{
	free(s->power);
	free(s->fpower);
	s->power = s->fpower = NULL;
	s->amp = s->freq_amp = NULL;
}
