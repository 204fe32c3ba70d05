#include "filerun.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"

#define READ_FRAMES 4096

int gw_filerun_open(const char *path, const char *config, struct gw_filerun *r)
{
	const struct gw_recording_info *in;
	char err[GW_ERR_MAX];
	int st;

	memset(r, 0, sizeof *r);
	st = gw_cli_load_config(config, &r->cfg);
	if (st)
		return st;
	snprintf(r->path, sizeof r->path, "%s", path);
	if (gw_recording_open(path, r->cfg.source.full_scale_v, &r->rec, err) < 0 ||
	    gw_config_map_recording(&r->cfg, r->rec, GW_MAP_AUTO, err) < 0) {
		fprintf(stderr, "%s: %s\n", gw_cli_who(), err);
		gw_filerun_close(r);
		return GW_EXIT_FAILURE;
	}
	in = gw_recording_info(r->rec);
	r->rate_hz = in->rate_hz;
	r->channels = in->channels;
	r->frames = in->frames;
	r->has_sidecar = in->sidecar[0] != '\0';
	snprintf(r->condition, sizeof r->condition, "%s", in->condition);
	return 0;
}

void gw_filerun_close(struct gw_filerun *r)
{
	gw_recording_close(r->rec);
	r->rec = NULL;
}

int64_t gw_filerun_read(struct gw_filerun *r, float *buf, int64_t n)
{
	char err[GW_ERR_MAX];

	return gw_recording_read(r->rec, buf, n, &r->bad_samples, err);
}

int gw_filerun_seek(struct gw_filerun *r, int64_t frame)
{
	return gw_recording_seek(r->rec, frame);
}

int gw_filerun_sensor(const struct gw_filerun *r, const char *name)
{
	if (r->cfg.n_sensors == 0) {
		fprintf(stderr, "%s: %s: no accelerometer (neither its sidecar nor %s names one)\n",
			gw_cli_who(), r->path, r->cfg.path);
		return -ENODEV;
	}
	if (!name)
		return 0;
	for (size_t i = 0; i < r->cfg.n_sensors; i++)
		if (strcmp(r->cfg.sensor[i].name, name) == 0)
			return (int)i;
	fprintf(stderr, "%s: %s has no sensor '%s'; it has:", gw_cli_who(), r->path, name);
	for (size_t i = 0; i < r->cfg.n_sensors; i++)
		fprintf(stderr, " %s", r->cfg.sensor[i].name);
	fputc('\n', stderr);
	return -ENOENT;
}

int gw_filerun_sensor_status(int refusal)
{
	return refusal == -ENODEV ? GW_EXIT_FAILURE : GW_EXIT_USAGE;
}

int gw_filerun_analyse(struct gw_filerun *r, const struct gw_analysis_opts *opts)
{
	struct gw_analysis *a = NULL;
	float *buf = NULL;
	const char *who = gw_cli_who();
	int st = GW_EXIT_FAILURE, e;

	struct gw_rig rig = gw_config_rig(&r->cfg);
	e = gw_analysis_new(&rig, r->rate_hz, opts, &a);
	if (e < 0) {
		fprintf(stderr, "%s: %s: the analysis refuses %s at %g Hz (%s)\n", who, r->path,
			r->cfg.path, r->rate_hz, e == -ENOMEM ? "out of memory" :
			"check [analysis], the sensors and the tacho");
		return GW_EXIT_FAILURE;
	}
	buf = malloc(sizeof *buf * READ_FRAMES * (size_t)r->channels);
	if (!buf || gw_filerun_seek(r, 0) < 0)
		goto out;
	for (;;) {
		int64_t n = gw_filerun_read(r, buf, READ_FRAMES);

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
	st = GW_EXIT_OK;
out:
	free(buf);
	gw_analysis_free(a);
	return st;
}

struct counter {
	void (*fn)(const struct gw_analysis_result *r, void *user);
	void *user;
	size_t blocks;
};

static void count(const struct gw_analysis_result *r, void *user)
{
	struct counter *c = user;

	c->blocks++;
	c->fn(r, c->user);
}

int gw_filerun_analyze_file(const char *file, const struct gw_config *cfg,
			    struct gw_chanmap *map, struct gw_rig *rig,
			    void (*on_result)(const struct gw_analysis_result *r, void *user),
			    void *user, size_t *blocks)
{
	const struct gw_recording_info *in;
	struct gw_recording *rec = NULL;
	struct gw_analysis *a = NULL;
	struct gw_analysis_opts o;
	struct counter c = { on_result, user, 0 };
	float *buf = NULL;
	const char *prog = gw_cli_who();
	char err[GW_ERR_MAX];
	uint64_t bad = 0;
	int status = GW_EXIT_FAILURE, r;
	int64_t got;

	gw_config_get_map(cfg, map);
	if (gw_recording_open(file, cfg->source.full_scale_v, &rec, err) < 0 ||
	    gw_recording_map(rec, GW_MAP_AUTO, map, err) < 0 ||
	    gw_recording_check_map(rec, map, cfg->path, err) < 0) {
		fprintf(stderr, "%s: %s\n", prog, err);
		goto out;
	}
	*rig = (struct gw_rig){ .gearbox = &cfg->gearbox, .sensor = map->sensor,
				.n_sensors = map->n_sensors,
				.tacho = map->has_tacho ? &map->tacho : NULL };
	in = gw_recording_info(rec);
	gw_analysis_opts_default(&o, &cfg->analysis);
	o.sweep_bin_rpm = cfg->analysis.sweep_blocks ? cfg->diagnosis.bin_rpm : 0;
	o.on_result = count;
	o.user = &c;
	r = gw_analysis_new(rig, in->rate_hz, &o, &a);
	if (r < 0) {
		fprintf(stderr, "%s: %s: cannot set up the analysis at %d Hz: %s\n", prog, file,
			in->rate_hz, strerror(-r));
		goto out;
	}
	buf = malloc(READ_FRAMES * (size_t)in->channels * sizeof *buf);
	if (!buf) {
		fprintf(stderr, "%s: out of memory\n", prog);
		goto out;
	}
	while ((got = gw_recording_read(rec, buf, READ_FRAMES, &bad, err)) > 0)
		gw_analysis_push(a, buf, (size_t)got, (size_t)in->channels);
	if (got < 0) {
		fprintf(stderr, "%s: %s\n", prog, err);
		goto out;
	}
	if (bad)
		fprintf(stderr, "%s: %s: %llu non-finite samples replaced by 0\n", prog, file,
			(unsigned long long)bad);
	if (blocks)
		*blocks = c.blocks;
	status = GW_EXIT_OK;
out:
	free(buf);
	gw_analysis_free(a);
	gw_recording_close(rec);
	return status;
}

static void on_block(const struct gw_analysis_result *res, void *user)
{
	struct gw_filerun_spectrum *s = user;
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

int gw_filerun_spectrum(struct gw_filerun *r, const char *sensor, const struct gw_analysis_opts *opts,
			struct gw_filerun_spectrum *s)
{
	struct gw_analysis_opts o;
	int idx = gw_filerun_sensor(r, sensor), st;

	memset(s, 0, sizeof *s);
	if (idx < 0)
		return gw_filerun_sensor_status(idx);
	s->sensor = r->cfg.sensor[idx].name;
	if (opts) {
		o = *opts;
	} else {
		gw_analysis_opts_default(&o, &r->cfg.analysis);
		o.sweep_bin_rpm = r->cfg.analysis.sweep_blocks ? r->cfg.diagnosis.bin_rpm : 0;
	}
	o.on_result = on_block;
	o.on_map = NULL;
	o.user = s;
	st = gw_filerun_analyse(r, &o);
	if (st)
		return st;
	if (s->blocks == 0 || !s->power || !s->fpower) {
		fprintf(stderr, "%s: %s: no complete analysis block (%.1f s at %g Hz; a block is %g "
			"carrier revolutions, and the tacho must lock)\n", gw_cli_who(), r->path,
			(double)r->frames / r->rate_hz, r->rate_hz, o.block_carrier_revs);
		return GW_EXIT_FAILURE;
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

void gw_filerun_spectrum_free(struct gw_filerun_spectrum *s)
{
	free(s->power);
	free(s->fpower);
	s->power = s->fpower = NULL;
	s->amp = s->freq_amp = NULL;
}
