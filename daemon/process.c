#include "process.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

struct gw_process {
	struct gw_analysis *an;
	struct gw_levels *lv;
	double rate_hz;
	int channels;
	gw_process_emit_fn emit;
	gw_process_levels_fn emit_levels;
	gw_process_map_fn map;
	void *user;
	const struct gw_block *cur;    /* the block being pushed, for latency */
	uint64_t blocks, results, gaps, levels;
	double rpm;
	double t0_s;                   /* stream time of the first frame pushed */
	uint64_t block0, next_block;   /* analysis block numbers go on over a reload */
};

/* From when the sample at stream time t_s was taken (the block's acquisition time minus the
 * samples after it) to now. */
static double latency_of(const struct gw_process *p, double t_s)
{
	const struct gw_block *b = p->cur;

	if (!b)
		return 0;
	const double block_end_s = (double)(b->first_frame + b->n_frames) / p->rate_hz;
	const double after_s = block_end_s - t_s;
	const double taken_ns = (double)b->acquired_ns - (after_s > 0 ? after_s * 1e9 : 0);

	return ((double)gw_now_ns() - taken_ns) * 1e-9;
}

static void on_levels(const struct gw_levels_result *r, void *user)
{
	struct gw_process *p = user;

	p->levels++;
	p->emit_levels(r, latency_of(p, r->t_end_s), p->user);
}

static void on_result(const struct gw_analysis_result *r, void *user)
{
	struct gw_process *p = user;
	/* the analysis counts time and blocks from its creation; a reload's new one starts
	 * mid-stream */
	struct gw_analysis_result ar = *r;
	double latency_s;

	ar.t_start_s += p->t0_s;
	ar.t_end_s += p->t0_s;
	ar.block += p->block0;
	p->next_block = ar.block + 1;
	latency_s = latency_of(p, ar.t_end_s);
	p->results++;
	p->rpm = ar.rpm_mean;
	p->emit(&ar, latency_s, p->user);
}

static void on_map(const struct gw_analysis_map_row *row, void *user)
{
	struct gw_process *p = user;
	struct gw_analysis_map_row mr = *row;

	mr.t_start_s += p->t0_s;
	mr.t_end_s += p->t0_s;
	p->map(&mr, p->user);
}

int gw_process_new(const struct gw_config *cfg, double rate_hz, int channels,
		   gw_process_emit_fn emit, gw_process_levels_fn emit_levels,
		   gw_process_map_fn map, void *user,
		   struct gw_process **out, char err[GW_ERR_MAX])
{
	struct gw_process *p = calloc(1, sizeof *p);
	struct gw_analysis_opts o;
	int r;

	if (!p)
		return -ENOMEM;
	gw_analysis_opts_default(&o, &cfg->analysis);
	o.sweep_bin_rpm = cfg->analysis.sweep_blocks ? cfg->diagnosis.bin_rpm : 0;
	o.on_result = on_result;
	o.user = p;
	if (map) {
		struct gw_kinematics k;

		/* the map frame in reference revolutions: carrier revolutions per input one at
		 * 1 Hz is the carrier's speed ratio */
		if (gw_kin_compute(&cfg->gearbox, 1.0, &k) == 0 && k.carrier_hz != 0) {
			o.map_revs = o.ref == GW_SHAFT_CARRIER ? GW_PROCESS_MAP_CARRIER_REVS :
				     GW_PROCESS_MAP_CARRIER_REVS / fabs(k.carrier_hz);
			o.on_map = on_map;
		}
	}
	struct gw_rig rig = gw_config_rig(cfg);
	r = gw_analysis_new(&rig, rate_hz, &o, &p->an);
	if (r < 0) {
		snprintf(err, GW_ERR_MAX, "%.300s: the analysis refuses this configuration at %g Hz: "
			 "%s", cfg->path, rate_hz, r == -ENOMEM ? "out of memory" : "invalid options");
		free(p);
		return r;
	}
	r = gw_levels_new(&rig, rate_hz, &cfg->analysis.levels, on_levels, p, &p->lv);
	if (r < 0) {
		snprintf(err, GW_ERR_MAX, "%.300s: [analysis] levels_interval_s %g s at %g Hz: %s",
			 cfg->path, cfg->analysis.levels.interval_s, rate_hz,
			 r == -ENOMEM ? "out of memory" : "refused (under two frames?)");
		gw_analysis_free(p->an);
		free(p);
		return r;
	}
	p->rate_hz = rate_hz;
	p->channels = channels;
	p->emit = emit;
	p->emit_levels = emit_levels;
	p->map = map;
	p->user = user;
	*out = p;
	return 0;
}

void gw_process_free(struct gw_process *p)
{
	if (!p)
		return;
	gw_analysis_free(p->an);
	gw_levels_free(p->lv);
	free(p);
}

int gw_process_push(struct gw_process *p, const struct gw_block *b)
{
	int r;

	if (!p->blocks)
		p->t0_s = (double)b->first_frame / p->rate_hz;
	if (b->gap_before && p->blocks) {
		gw_analysis_gap(p->an);
		gw_levels_gap(p->lv);
		p->gaps++;
	}
	p->blocks++;
	if (!b->n_frames)
		return 0;
	p->cur = b;
	r = gw_analysis_push(p->an, b->data, b->n_frames, b->channels);
	if (r == 0) {
		struct gw_analysis_speed sp;

		/* a dead tacho (not a stopped machine): the levels take the analysis' speed */
		gw_analysis_speed(p->an, &sp);
		gw_levels_speed_override(p->lv, sp.tacho != GW_TACHO_OK && !sp.stopped,
					 isfinite(sp.rpm) ? sp.rpm : sp.vibration_rpm);
		r = gw_levels_push(p->lv, b->first_frame, b->data, b->n_frames, b->channels);
	}
	p->cur = NULL;
	return r;
}

uint64_t gw_process_blocks(const struct gw_process *p)
{
	return p->blocks;
}

uint64_t gw_process_results(const struct gw_process *p)
{
	return p->results;
}

uint64_t gw_process_gaps(const struct gw_process *p)
{
	return p->gaps;
}

double gw_process_rpm(const struct gw_process *p)
{
	return p->rpm;
}

double gw_process_levels_rpm(const struct gw_process *p)
{
	return p->lv ? gw_levels_rpm(p->lv) : NAN;
}

enum gw_opstate gw_process_opstate(const struct gw_process *p)
{
	return p->lv ? gw_levels_state(p->lv) : GW_OPSTATE_UNKNOWN;
}

void gw_process_speed(const struct gw_process *p, struct gw_analysis_speed *out)
{
	gw_analysis_speed(p->an, out);
}

uint64_t gw_process_levels(const struct gw_process *p)
{
	return p->levels;
}

void gw_process_continue(struct gw_process *p, const struct gw_process *old)
{
	p->block0 = p->next_block = old->next_block;
	p->results = old->results;
	p->gaps = old->gaps;
	p->rpm = old->rpm;
	p->levels = old->levels;
}
