#include "simrun.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "model.h"
#include "profile.h"

#define CHUNK 4096

int gw_simrun(const struct gw_config *cfg, const struct gw_simrun_opts *o,
	      char err[GW_ERR_MAX])
{
	struct gw_profile *prof = NULL;
	struct gw_model *m = NULL;
	struct gw_analysis *an = NULL;
	struct gw_analysis_opts ao;
	struct gw_sim_opts so;
	float *buf = NULL;
	size_t ch, total;
	int r;

	r = gw_profile_parse(o->profile, &prof, err);
	if (r < 0)
		return r;
	gw_sim_opts_default(&so);
	r = gw_condition_parse(o->condition, &so.condition);
	if (r < 0) {
		snprintf(err, GW_ERR_MAX, "condition '%s': expected healthy, spall, crack or combined",
			 o->condition);
		goto cleanup;
	}
	so.spall_severity = o->spall_severity;
	so.crack_severity = o->crack_severity;
	so.load_nm = o->load_nm;
	so.rate_hz = o->rate_hz;
	so.noise_g = o->noise_g;
	so.seed = o->seed;
	so.profile = prof;
	so.model = o->model;
	so.planar = o->planar;
	r = gw_model_new(cfg, &so, &m, err);
	if (r < 0)
		goto cleanup;
	gw_analysis_opts_default(&ao, &cfg->analysis);
	ao.sweep_bin_rpm = cfg->analysis.sweep_blocks ? cfg->diagnosis.bin_rpm : 0;
	if (o->block_carrier_revs > 0)
		ao.block_carrier_revs = o->block_carrier_revs;
	ao.on_result = o->on_result;
	ao.user = o->user;
	struct gw_rig rig = gw_config_rig(cfg);
	r = gw_analysis_new(&rig, o->rate_hz, &ao, &an);
	if (r < 0) {
		snprintf(err, GW_ERR_MAX, "the analysis refuses this configuration at %g Hz", o->rate_hz);
		goto cleanup;
	}
	ch = gw_model_channels(m);
	buf = malloc(CHUNK * ch * sizeof *buf);
	if (!buf) {
		r = -ENOMEM;
		snprintf(err, GW_ERR_MAX, "out of memory");
		goto cleanup;
	}
	total = (size_t)llround(o->seconds * o->rate_hz);
	for (size_t done = 0; done < total;) {
		const size_t n = total - done < CHUNK ? total - done : CHUNK;

		r = gw_model_run(m, buf, n);
		if (r < 0) {
			snprintf(err, GW_ERR_MAX, "the model's response is not finite at t = %.3f s",
				 gw_model_time_s(m));
			goto cleanup;
		}
		if (o->on_frames) {
			r = o->on_frames(buf, n, ch, o->user);
			if (r < 0) {
				snprintf(err, GW_ERR_MAX, "writing the simulated frames failed");
				goto cleanup;
			}
		}
		r = gw_analysis_push(an, buf, n, ch);
		if (r < 0) {
			snprintf(err, GW_ERR_MAX, "the analysis rejected %zu channels", ch);
			goto cleanup;
		}
		done += n;
	}
	r = 0;
cleanup:
	free(buf);
	gw_analysis_free(an);
	gw_model_free(m);
	gw_profile_free(prof);
	return r;
}
