#include "process.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

struct gw_process {
	struct gw_analysis *an;
	double rate_hz;
	int channels;
	gw_process_emit_fn emit;
	gw_process_map_fn map;
	void *user;
	const struct gw_block *cur;    /* the block being pushed, for latency */
	uint64_t blocks, results, gaps;
	double rpm;
	double t0_s;                   /* stream time of the first frame pushed */
	uint64_t block0, next_block;   /* analysis block numbers go on over a reload */
};

static void on_result(const struct gw_analysis_result *r, void *user)
{
	struct gw_process *p = user;
	const struct gw_block *b = p->cur;
	/* the analysis counts time and blocks from its creation; a reload's new one starts
	 * mid-stream */
	struct gw_analysis_result ar = *r;
	double latency_s = 0;

	ar.t_start_s += p->t0_s;
	ar.t_end_s += p->t0_s;
	ar.block += p->block0;
	p->next_block = ar.block + 1;
	if (b) {
		const double block_end_s = (double)(b->first_frame + b->n_frames) / p->rate_hz;
		const double after_s = block_end_s - ar.t_end_s;
		const double taken_ns = (double)b->acquired_ns - (after_s > 0 ? after_s * 1e9 : 0);

		latency_s = ((double)gw_now_ns() - taken_ns) * 1e-9;
	}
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
		   gw_process_emit_fn emit, gw_process_map_fn map, void *user,
		   struct gw_process **out, char err[GW_ERR_MAX])
{
	struct gw_process *p = calloc(1, sizeof *p);
	struct gw_analysis_opts o;
	int r;

	if (!p)
		return -ENOMEM;
	gw_analysis_opts_default(&o, &cfg->analysis);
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
	p->rate_hz = rate_hz;
	p->channels = channels;
	p->emit = emit;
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
	free(p);
}

int gw_process_push(struct gw_process *p, const struct gw_block *b)
{
	int r;

	if (!p->blocks)
		p->t0_s = (double)b->first_frame / p->rate_hz;
	if (b->gap_before && p->blocks) {
		gw_analysis_gap(p->an);
		p->gaps++;
	}
	p->blocks++;
	if (!b->n_frames)
		return 0;
	p->cur = b;
	r = gw_analysis_push(p->an, b->data, b->n_frames, b->channels);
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

void gw_process_continue(struct gw_process *p, const struct gw_process *old)
{
	p->block0 = p->next_block = old->next_block;
	p->results = old->results;
	p->gaps = old->gaps;
	p->rpm = old->rpm;
}
