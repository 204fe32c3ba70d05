#include "recording.h"

#include <errno.h>
#include <sndfile.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sidecar.h"

#define READ_FRAMES 8192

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

int gw_recording_analyze(const char *prog, const char *file, const struct gw_config *cfg_in,
			 struct gw_config *effective,
			 void (*on_result)(const struct gw_analysis_result *r, void *user),
			 void *user, size_t *blocks)
{
	SF_INFO info = { 0 };
	SNDFILE *sf = sf_open(file, SFM_READ, &info);
	struct gw_config *cfg = effective ? effective : malloc(sizeof *cfg);
	struct gw_analysis *a = NULL;
	struct gw_analysis_opts o;
	struct counter c = { on_result, user, 0 };
	float *buf = NULL;
	char side[4096], err[GW_ERR_MAX];
	int status = 1, r;
	sf_count_t got;

	if (!sf) {
		fprintf(stderr, "%s: %s: %s\n", prog, file, sf_strerror(NULL));
		goto out;
	}
	if (!cfg) {
		fprintf(stderr, "%s: out of memory\n", prog);
		goto out;
	}
	*cfg = *cfg_in;
	if (gw_sidecar_path_for(file, side, sizeof side) == 0) {
		struct gw_sidecar *sc = malloc(sizeof *sc);

		if (!sc)
			goto out;
		r = gw_sidecar_read(side, sc, err);
		if (r == 0)
			r = gw_sidecar_apply(sc, cfg, err);
		free(sc);
		if (r < 0 && r != -ENOENT) {
			fprintf(stderr, "%s: %s\n", prog, err);
			goto out;
		}
	}
	for (size_t i = 0; i < cfg->n_sensors; i++)
		if (cfg->sensor[i].channel >= info.channels) {
			fprintf(stderr, "%s: %s has %d channel(s) but sensor '%s' is on channel %d\n",
				prog, file, info.channels, cfg->sensor[i].name, cfg->sensor[i].channel);
			goto out;
		}
	if (!cfg->n_sensors || !cfg->has_tacho || cfg->tacho.channel >= info.channels) {
		fprintf(stderr, "%s: %s: the channel map needs an accelerometer and a tacho within "
			"its %d channels\n", prog, file, info.channels);
		goto out;
	}
	gw_analysis_opts_default(&o, cfg);
	o.on_result = count;
	o.user = &c;
	r = gw_analysis_new(cfg, info.samplerate, &o, &a);
	if (r < 0) {
		fprintf(stderr, "%s: %s: cannot set up the analysis at %d Hz: %s\n", prog, file,
			info.samplerate, strerror(-r));
		goto out;
	}
	buf = malloc(READ_FRAMES * (size_t)info.channels * sizeof *buf);
	if (!buf) {
		fprintf(stderr, "%s: out of memory\n", prog);
		goto out;
	}
	while ((got = sf_readf_float(sf, buf, READ_FRAMES)) > 0)
		gw_analysis_push(a, buf, (size_t)got, (size_t)info.channels);
	if (blocks)
		*blocks = c.blocks;
	status = 0;
out:
	free(buf);
	gw_analysis_free(a);
	if (sf)
		sf_close(sf);
	if (cfg != effective)
		free(cfg);
	return status;
}
