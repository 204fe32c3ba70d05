#include "analysis.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dsp/cot.h"
#include "dsp/ospec.h"
#include "dsp/tsa.h"

#define G_MS2 9.80665
#define CHUNK 1024           /* input is processed in absolute chunks: block-size invariance */
#define STAGE 256            /* angle samples per gw_cot_run call */
#define VFRAME 16384         /* velocity / frequency spectrum frame */
#define VEL_LO_HZ 10.0
#define VEL_HI_HZ 1000.0
#define FEATS_PER_ACCEL 48
#define MAX_SEGMENTS 16      /* hops per block at most: each keeps a frequency spectrum */
#define N_GLOBAL_FEATS 8
#define SLOPE_PTS 64         /* speed points of the sweep detection (one every 0.1 s) */

/* What the time domain gives per hop of a block (a block is its last n_seg hops): the
 * moments, the velocity frames completed in it and their power spectrum. */
struct seg_acc {
	struct gw_metrics_moments mom;
	double vel_ms_sum, *freq_pow;
	size_t vel_frames;
};

struct accel {
	const struct gw_sensor_cfg *cfg;
	double scale;                    /* volts -> m/s^2 */
	struct seg_acc seg[MAX_SEGMENTS];
	/* the block's totals over its hops, as accel_block reads them */
	struct gw_metrics_moments mom;
	double vel_ms_sum, *freq_pow;
	size_t vel_frames;
	float *vframe;
	size_t vfill;
	float *ring;                     /* the last block_len angle samples (n_seg > 1, sweeps) */
	struct seg_acc sw;               /* the sweep block's time domain */
	double res_var_sum;              /* NA4's running average */
	size_t res_var_n;
	float *block;
	double *order_amp, *order_rect, *env_amp, *freq_amp;
	double *tsa, *reg, *res, *dif, *tsa_amp;
	double *planet_avg, *sun_avg;
	struct gw_accel_result r;
};

struct gw_analysis {
	struct gw_gearbox gearbox;
	struct gw_sensor_cfg sensor[GW_MAX_SENSORS];
	struct gw_analysis_opts o;
	double rate_hz;
	struct gw_kinematics kin;        /* at 1 Hz input: orders and ratios */
	double carrier_per_ref;          /* carrier revolutions per reference revolution */
	double input_per_ref;
	int spr, spr_c;                  /* reference and carrier-TSA samples per revolution */
	double max_order;
	size_t block_revs, block_len, carrier_revs, map_len;
	size_t n_seg, hop_len;           /* hops per block, angle samples per hop */
	size_t n_accel;
	int map[GW_MAX_SENSORS];
	int tacho_channel, max_channel;
	struct accel acc[GW_MAX_SENSORS];
	struct gw_tacho *tacho;
	struct gw_tacholess *tl;         /* the vibration's angle (NULL: no fallback) */
	enum gw_speed_source src;        /* whose angle the order tracking reads */
	struct gw_analysis_speed sp;
	uint64_t win_pulses, win_accepted, seen_pulses;
	double win_t0, last_pulse_s, ok_since_s, bad_since_s;
	bool win_noisy, vib_seeded, nominal_seeded;
	struct gw_cot *cot;
	struct gw_ospec *ospec, *vspec, *mspec;
	struct gw_tsa *tsa;
	float *tsa_in;                   /* carrier-domain resampled block (reference = input) */
	float *ybuf;
	struct gw_cot_sample sbuf[STAGE];
	double *vamp, *map_amp;
	bool planets;
	size_t planet_len, sun_len;
	double *planet_work;
	float *map_buf;
	size_t map_fill;
	double map_t0;
	uint64_t pushed;
	size_t fill;                     /* angle samples of the block so far (<= block_len) */
	size_t seg_fill, cur_seg, n_done; /* of the current hop; its slot; hops complete */
	size_t wpos;                     /* next slot of the ring */
	uint64_t consumed;
	uint64_t consume_to;         /* time samples the angle samples so far have passed */
	double t_start, rps_min, rps_max;
	double seg_t0[MAX_SEGMENTS], seg_rmin[MAX_SEGMENTS], seg_rmax[MAX_SEGMENTS];
	double seg_ls[MAX_SEGMENTS][5];  /* n, sum t, sum v, sum t v, sum t^2 of the speed */
	double block_slope;              /* the block's least-squares speed slope, rev/s^2 */
	/* the block being finished: the whole one, or a sweep block of size_revs[i] */
	size_t cur_len, cur_revs, cur_crevs;
	struct gw_ospec *cur_ospec;
	/* sweep blocks (opts.sweep_bin_rpm): the sizes a sweep block may have, ascending */
	size_t n_sizes, size_revs[MAX_SEGMENTS];
	struct gw_ospec *size_ospec[MAX_SEGMENTS];
	bool sweeping;
	size_t sw_fill;
	double sw_t0, sw_rmin, sw_rmax, sw_ls[5];
	/* the speed every 0.1 s over the last state_dwell_s, for the sweep's detection */
	double st_t[SLOPE_PTS], st_v[SLOPE_PTS];
	size_t st_n, st_head;
	uint64_t block_seq, gaps, dropped;
	struct gw_accel_result results[GW_MAX_SENSORS];
	struct gw_feature *feat;
	size_t n_feat;
};

void gw_analysis_opts_default(struct gw_analysis_opts *o, const struct gw_analysis_cfg *c)
{
	memset(o, 0, sizeof *o);
	o->ref = GW_SHAFT_CARRIER;
	o->block_carrier_revs = 48;
	o->block_hop_carrier_revs = 0;
	o->n_mesh_harmonics = 3;
	o->n_sidebands = 3;
	o->tacho = GW_TACHO_ANALOG;
	o->history_s = 4;
	o->fallback = GW_FALLBACK_VIBRATION;
	o->stopped_rpm = 60;
	o->steady_band_pct = 2;
	o->ramp_rpm_per_s = 20;
	o->state_dwell_s = 3;
	o->sweep_min_carrier_revs = 8;
	if (c) {
		o->ref = c->reference;
		o->block_carrier_revs = c->block_carrier_revs;
		/* 0 in the configuration: a hop of at most GW_ANALYSIS_AUTO_HOP carrier revolutions */
		o->block_hop_carrier_revs = c->block_hop_carrier_revs > 0 ? c->block_hop_carrier_revs
									  : -1;
		o->max_order = c->max_order;
		o->samples_per_rev = c->samples_per_rev;
		o->n_mesh_harmonics = c->mesh_harmonics;
		o->n_sidebands = c->sidebands;
		o->history_s = c->history_s;
		o->fallback = c->speed_fallback;
		o->nominal_rpm = c->nominal_rpm;
		o->stopped_rpm = c->levels.stopped_rpm;
		o->steady_band_pct = c->levels.steady_band_pct;
		o->ramp_rpm_per_s = c->levels.ramp_rpm_per_s;
		o->state_dwell_s = c->levels.state_dwell_s;
		o->sweep_min_carrier_revs = c->sweep_min_carrier_revs;
	}
}

const char *const gw_speed_fallback_names[] = { "vibration", "none", NULL };

const char *gw_speed_source_name(enum gw_speed_source s)
{
	return s == GW_SPEED_TACHO ? "tacho" : s == GW_SPEED_VIBRATION ? "vibration" : "none";
}

const char *gw_tacho_state_name(enum gw_tacho_state s)
{
	return s == GW_TACHO_OK ? "ok" : s == GW_TACHO_FLAT ? "flat" : "noise";
}

int gw_analysis_cfg_check(const struct gw_analysis_cfg *c, struct gw_check *ck)
{
	static const char *const spr_key[] = { "samples_per_rev", NULL };
	static const char *const order_keys[] = { "samples_per_rev", "max_order", NULL };
	const int spr = c->samples_per_rev;

	if (spr && (spr < 8 || (spr & (spr - 1))))
		return gw_check_fail(ck, spr_key, "samples_per_rev %d must be 0 (auto) or a power "
				     "of two >= 8", spr);
	if (spr && c->max_order > 0.45 * spr)
		return gw_check_fail(ck, order_keys, "max_order %g needs samples_per_rev >= %g",
				     c->max_order, c->max_order / 0.45);
	if (c->block_hop_carrier_revs > 0) {
		static const char *const hop_keys[] = { "block_carrier_revs",
							"block_hop_carrier_revs", NULL };
		const double k = c->block_carrier_revs / c->block_hop_carrier_revs;

		if (!(fabs(k - round(k)) < 1e-9 && k >= 1 && k <= MAX_SEGMENTS))
			return gw_check_fail(ck, hop_keys, "block_carrier_revs %g must be 1 to %d "
					     "times block_hop_carrier_revs %g", c->block_carrier_revs,
					     MAX_SEGMENTS, c->block_hop_carrier_revs);
	}
	return gw_levels_cfg_check(&c->levels, ck);
}

static int pow2_at_least(double x)
{
	int p = 8;

	while (p < x && p < (1 << 20))
		p <<= 1;
	return p;
}

void gw_analysis_free(struct gw_analysis *a)
{
	if (!a)
		return;
	for (size_t i = 0; i < a->n_accel; i++) {
		struct accel *c = &a->acc[i];

		free(c->vframe);
		free(c->freq_pow);
		for (size_t k = 0; k < MAX_SEGMENTS; k++)
			free(c->seg[k].freq_pow);
		free(c->sw.freq_pow);
		free(c->ring);
		free(c->block);
		free(c->order_amp);
		free(c->order_rect);
		free(c->env_amp);
		free(c->freq_amp);
		free(c->tsa);
		free(c->reg);
		free(c->res);
		free(c->dif);
		free(c->tsa_amp);
		free(c->planet_avg);
		free(c->sun_avg);
	}
	free(a->planet_work);
	gw_tacho_free(a->tacho);
	gw_tacholess_free(a->tl);
	gw_cot_free(a->cot);
	gw_ospec_free(a->ospec);
	for (size_t k = 0; k < a->n_sizes; k++)
		if (a->size_ospec[k] != a->ospec)
			gw_ospec_free(a->size_ospec[k]);
	gw_ospec_free(a->vspec);
	gw_ospec_free(a->mspec);
	gw_tsa_free(a->tsa);
	free(a->tsa_in);
	free(a->ybuf);
	free(a->vamp);
	free(a->map_amp);
	free(a->map_buf);
	free(a->feat);
	free(a);
}

static double shaft_hz(const struct gw_analysis *a, enum gw_shaft s)
{
	return s == GW_SHAFT_CARRIER ? fabs(a->kin.carrier_hz) : 1.0;
}

int gw_analysis_new(const struct gw_rig *rig, double rate_hz,
		    const struct gw_analysis_opts *opts, struct gw_analysis **out)
{
	/* external pulses or angles need no tacho section: one pulse per input revolution */
	static const struct gw_tacho_cfg no_tacho = { .pulses_per_rev = 1,
						      .shaft = GW_SHAFT_INPUT };
	const struct gw_tacho_cfg *tacho = rig->tacho ? rig->tacho : &no_tacho;
	const struct gw_gearbox *gb = rig->gearbox;
	struct gw_analysis *a;
	int r = -ENOMEM;

	if (!(rate_hz > 0) || rig->n_sensors < 1 || rig->n_sensors > GW_MAX_SENSORS ||
	    (opts->tacho == GW_TACHO_ANALOG && !rig->tacho) ||
	    gb->held != GW_MEMBER_RING || gb->input == GW_MEMBER_RING ||
	    !(opts->block_carrier_revs >= 2) || opts->n_mesh_harmonics < 1 ||
	    opts->n_mesh_harmonics > GW_MAX_MESH_HARMONICS || opts->n_sidebands < 1 ||
	    opts->n_sidebands > GW_MAX_SIDEBANDS || opts->max_order < 0 || opts->map_revs < 0)
		return -EINVAL;
	a = calloc(1, sizeof *a);
	if (!a)
		return -ENOMEM;
	a->gearbox = *gb;
	memcpy(a->sensor, rig->sensor, rig->n_sensors * sizeof *rig->sensor);
	a->o = *opts;
	a->rate_hz = rate_hz;
	if (!(a->o.history_s > 0))
		a->o.history_s = 4;
	if (gw_kin_compute(gb, 1.0, &a->kin) < 0 || !(fabs(a->kin.carrier_hz) > 0)) {
		r = -EINVAL;
		goto fail;
	}
	/* kinematics at 1 Hz input: shaft_hz(carrier) is the carrier's speed per input speed */
	a->carrier_per_ref = shaft_hz(a, GW_SHAFT_CARRIER) / shaft_hz(a, opts->ref);
	a->input_per_ref = 1.0 / shaft_hz(a, opts->ref);
	a->max_order = opts->max_order > 0 ? opts->max_order : 200 * a->carrier_per_ref;
	a->spr = opts->samples_per_rev ? opts->samples_per_rev : pow2_at_least(2.5 * a->max_order);
	if (a->spr < 8 || (a->spr & (a->spr - 1)) || a->max_order > 0.45 * a->spr ||
	    gb->zr * a->carrier_per_ref >= a->max_order) {
		r = -EINVAL;
		goto fail;
	}
	a->spr_c = opts->ref == GW_SHAFT_CARRIER ? a->spr
						 : pow2_at_least(2.5 * a->max_order / a->carrier_per_ref);
	a->block_revs = (size_t)lround(opts->block_carrier_revs / a->carrier_per_ref);
	a->block_len = a->block_revs * (size_t)a->spr;
	a->carrier_revs = (size_t)floor((double)a->block_revs * a->carrier_per_ref + 1e-9);
	a->map_len = (size_t)lround(opts->map_revs * a->spr);
	a->n_seg = opts->block_hop_carrier_revs > 0
			   ? (size_t)lround(opts->block_carrier_revs / opts->block_hop_carrier_revs)
			   : 1;
	if (opts->block_hop_carrier_revs < 0) {
		/* auto: the fewest hops of at most GW_ANALYSIS_AUTO_HOP carrier revolutions that
		 * cut the block into equal whole numbers of angle samples */
		size_t k = (size_t)ceil(opts->block_carrier_revs / GW_ANALYSIS_AUTO_HOP - 1e-9);

		while (k > 1 && k <= MAX_SEGMENTS && a->block_len % k)
			k++;
		a->n_seg = k >= 1 && k <= MAX_SEGMENTS ? k : 1;
	}
	if (a->n_seg < 1 || a->n_seg > MAX_SEGMENTS || a->block_len % a->n_seg) {
		r = -EINVAL;
		goto fail;
	}
	a->hop_len = a->block_len / a->n_seg;
	a->n_accel = rig->n_sensors;
	a->max_channel = -1;
	for (size_t i = 0; i < a->n_accel; i++) {
		struct accel *c = &a->acc[i];

		c->cfg = &a->sensor[i];
		c->scale = G_MS2 * 1000.0 / c->cfg->sensitivity_mv_per_g;
		a->map[i] = c->cfg->channel;
		if (c->cfg->channel > a->max_channel)
			a->max_channel = c->cfg->channel;
	}
	a->tacho_channel = opts->tacho == GW_TACHO_ANALOG ? tacho->channel : -1;
	if (a->tacho_channel > a->max_channel)
		a->max_channel = a->tacho_channel;

	struct gw_tacho_opts to;

	gw_tacho_opts_default(&to);
	to.rate_hz = rate_hz;
	if (rig->tacho) {
		to.threshold_v = tacho->threshold_v;
		to.hysteresis_v = tacho->hysteresis_v;
	}
	to.pulses_per_rev = tacho->pulses_per_rev;
	to.ratio = shaft_hz(a, opts->ref) / shaft_hz(a, tacho->shaft);
	/* the tacho's latency (two pulses) must stay well inside the history */
	to.timeout_s = 0.4 * a->o.history_s;
	struct gw_cot_opts co = { .rate_hz = rate_hz, .n_channels = a->n_accel,
				  .samples_per_rev = a->spr, .max_order = a->max_order,
				  .history_s = a->o.history_s };
	struct gw_tsa_opts tso = { .spr = (size_t)a->spr_c, .mesh_order = gb->zr,
				   .n_shaft_harmonics = 2, .n_sidebands = 1 };

	if ((r = gw_tacho_new(&to, &a->tacho)) < 0 || (r = gw_cot_new(&co, &a->cot)) < 0 ||
	    (r = gw_ospec_new_for(a->block_len, GW_OSPEC_ENVELOPE, &a->ospec)) < 0 ||
	    (r = gw_ospec_new_for(VFRAME, GW_OSPEC_POWER, &a->vspec)) < 0 ||
	    (r = gw_tsa_new(&tso, &a->tsa)) < 0 ||
	    (a->map_len >= 16 &&
	     (r = gw_ospec_new_for(a->map_len, GW_OSPEC_AMPLITUDE, &a->mspec)) < 0))
		goto fail;
	if (a->o.fallback == GW_FALLBACK_VIBRATION || a->o.vibration_only) {
		/* the lines a ring-mounted sensor hears strongest near the mesh: carrier orders
		 * that are multiples of the planet count within one count of Zr, and Zr */
		struct gw_tacholess_opts vo = { .rate_hz = rate_hz,
						.ratio = shaft_hz(a, opts->ref), /* per input rev */
						.min_rpm = a->o.stopped_rpm > 0 ? a->o.stopped_rpm : 60 };
		const int np = gb->n_planets > 0 ? gb->n_planets : 1;
		const double cpi = fabs(a->kin.carrier_hz);

		for (int k = (gb->zr - np) / np; k * np <= gb->zr + np; k++)
			if (k > 0 && abs(k * np - gb->zr) <= np && k * np != gb->zr &&
			    vo.n_orders < GW_TACHOLESS_MAX_ORDERS - 1)
				vo.orders[vo.n_orders++] = k * np * cpi;
		vo.orders[vo.n_orders++] = gb->zr * cpi;
		if (rate_hz >= 1600 && (r = gw_tacholess_new(&vo, &a->tl)) < 0)
			goto fail;
	}
	a->src = GW_SPEED_TACHO;
	a->sp = (struct gw_analysis_speed){ .source = GW_SPEED_TACHO, .tacho = GW_TACHO_FLAT,
					    .tacho_ok_s = NAN, .tacho_rpm = NAN,
					    .vibration_rpm = NAN, .vibration_snr_db = NAN,
					    .rpm = NAN };
	a->last_pulse_s = NAN;
	a->ok_since_s = NAN;
	a->bad_since_s = NAN;
	a->cur_len = a->block_len;
	a->cur_revs = a->block_revs;
	a->cur_crevs = a->carrier_revs;
	a->cur_ospec = a->ospec;
	if (a->o.sweep_bin_rpm > 0) {
		/* whole fractions of the block, of whole revolutions and at least 2 carrier
		 * revolutions (the TSA's), smallest first; the whole block last */
		for (size_t k = MAX_SEGMENTS; k >= 1; k--) {
			const size_t revs = a->block_revs / k;

			if (a->block_revs % k ||
			    (double)revs * a->carrier_per_ref < fmax(2, a->o.sweep_min_carrier_revs) - 1e-9 ||
			    (a->n_sizes && a->size_revs[a->n_sizes - 1] == revs))
				continue;
			a->size_revs[a->n_sizes] = revs;
			if (k == 1)
				a->size_ospec[a->n_sizes] = a->ospec;
			else if ((r = gw_ospec_new_for(revs * (size_t)a->spr, GW_OSPEC_ENVELOPE,
						       &a->size_ospec[a->n_sizes])) < 0)
				goto fail;
			a->n_sizes++;
		}
	}
	r = -ENOMEM;
	const size_t nb = a->block_len / 2 + 1, vb = VFRAME / 2 + 1, sc = (size_t)a->spr_c;

	for (size_t i = 0; i < a->n_accel; i++) {
		struct accel *c = &a->acc[i];

		c->vframe = malloc(VFRAME * sizeof(float));
		c->freq_pow = calloc(vb, sizeof(double));
		for (size_t k = 0; k < a->n_seg; k++) {
			c->seg[k].freq_pow = calloc(vb, sizeof(double));
			if (!c->seg[k].freq_pow)
				goto fail;
		}
		if ((a->n_seg > 1 || a->o.sweep_bin_rpm > 0) &&
		    !(c->ring = malloc(a->block_len * sizeof(float))))
			goto fail;
		if (a->o.sweep_bin_rpm > 0 && !(c->sw.freq_pow = calloc(vb, sizeof(double))))
			goto fail;
		c->freq_amp = calloc(vb, sizeof(double));
		c->block = malloc(a->block_len * sizeof(float));
		c->order_amp = calloc(nb, sizeof(double));
		c->order_rect = calloc(nb, sizeof(double));
		c->env_amp = calloc(nb, sizeof(double));
		c->tsa = calloc(sc, sizeof(double));
		c->reg = calloc(sc, sizeof(double));
		c->res = calloc(sc, sizeof(double));
		c->dif = calloc(sc, sizeof(double));
		c->tsa_amp = calloc(sc / 2 + 1, sizeof(double));
		if (!c->vframe || !c->freq_pow || !c->freq_amp || !c->block || !c->order_amp ||
		    !c->order_rect || !c->env_amp || !c->tsa || !c->reg || !c->res || !c->dif || !c->tsa_amp)
			goto fail;
	}
	a->planets = opts->ref == GW_SHAFT_CARRIER && rig->tacho &&
		     tacho->shaft == GW_SHAFT_CARRIER && tacho->pulses_per_rev == 1;
	if (a->planets) {
		a->planet_len = (size_t)pow2_at_least(8.0 * gb->zp);
		a->sun_len = (size_t)pow2_at_least(8.0 * gb->zs);
		size_t w = a->planet_len > a->sun_len ? a->planet_len : a->sun_len;

		a->planet_work = malloc((size_t)(gb->n_planets + 1) * w * sizeof(double));
		if (!a->planet_work)
			goto fail;
		for (size_t i = 0; i < a->n_accel; i++) {
			a->acc[i].planet_avg = malloc((size_t)gb->n_planets * a->planet_len *
						      sizeof(double));
			a->acc[i].sun_avg = malloc(a->sun_len * sizeof(double));
			if (!a->acc[i].planet_avg || !a->acc[i].sun_avg)
				goto fail;
		}
	}
	a->tsa_in = malloc((a->carrier_revs + 1) * sc * sizeof(float));
	/* NOLINTNEXTLINE(clang-analyzer-optin.portability.UnixAPI): n_sensors >= 1 above */
	a->ybuf = malloc(STAGE * a->n_accel * sizeof(float));
	a->vamp = malloc(vb * sizeof(double));
	a->feat = calloc(a->n_accel * FEATS_PER_ACCEL + N_GLOBAL_FEATS, sizeof *a->feat);
	if (a->map_len >= 16) {
		a->map_buf = malloc(a->map_len * sizeof(float));
		a->map_amp = malloc((a->map_len / 2 + 1) * sizeof(double));
		if (!a->map_buf || !a->map_amp)
			goto fail;
	}
	if (!a->tsa_in || !a->ybuf || !a->vamp || !a->feat)
		goto fail;
	*out = a;
	return 0;
fail:
	gw_analysis_free(a);
	return r;
}

int gw_analysis_samples_per_rev(const struct gw_analysis *a)
{
	return a->spr;
}

double gw_analysis_max_order(const struct gw_analysis *a)
{
	return a->max_order;
}

/* A hop begins: its slot (the oldest hop's, when the block is full) starts empty. Velocity
 * frames do not straddle hops, so that a block is the same whatever came before it. */
static void start_seg(struct gw_analysis *a)
{
	for (size_t i = 0; i < a->n_accel; i++) {
		struct seg_acc *g = &a->acc[i].seg[a->cur_seg];

		gw_metrics_moments_init(&g->mom);
		g->vel_ms_sum = 0;
		g->vel_frames = 0;
		memset(g->freq_pow, 0, (VFRAME / 2 + 1) * sizeof(double));
		a->acc[i].vfill = 0;
	}
	a->seg_fill = 0;
	memset(a->seg_ls[a->cur_seg], 0, sizeof a->seg_ls[0]);
}

/* Nothing of a block yet (the start, a new tacho epoch, a gap). */
static void start_block(struct gw_analysis *a)
{
	a->fill = 0;
	a->cur_seg = 0;
	a->n_done = 0;
	a->wpos = 0;
	start_seg(a);
}

/* Velocity RMS in the ISO band from one Hann frame: with periodic Hann, the mean square of a
 * bin is amp^2 / 3 (window energy correction (sum w)^2 / (2 N sum w^2) = 1/3). */
static void velocity_frame(struct gw_analysis *a, struct accel *c)
{
	const size_t vb = VFRAME / 2 + 1;
	const double df = a->rate_hz / VFRAME;
	struct seg_acc *g = &c->seg[a->cur_seg];
	double ms = 0;

	const double s2 = c->scale * c->scale;
	/* the band's bins: i df in [VEL_LO_HZ, VEL_HI_HZ] */
	const size_t lo = (size_t)ceil(VEL_LO_HZ / df), hi = (size_t)floor(VEL_HI_HZ / df);

	/* restrict: the spectra are separate arrays, and the loops are vector code */
	const double *restrict vamp = a->vamp;
	double *restrict fp = g->freq_pow;

	gw_ospec_power(a->vspec, c->vframe, a->vamp);
	for (size_t i = 0; i < vb; i++)
		fp[i] += vamp[i] * s2;
	for (size_t i = lo > 1 ? lo - 1 : 1; i <= hi + 1 && i < vb; i++) {
		const double f = (double)i * df, w = 2 * M_PI * f;

		if (f >= VEL_LO_HZ && f <= VEL_HI_HZ)
			ms += a->vamp[i] * s2 / (w * w) / 3;
	}
	g->vel_ms_sum += ms;
	g->vel_frames++;
	if (a->sweeping) {
		double *restrict sp = c->sw.freq_pow;

		for (size_t i = 0; i < vb; i++) {
			const double v = vamp[i] * c->scale;

			sp[i] += v * v;
		}
		c->sw.vel_ms_sum += ms;
		c->sw.vel_frames++;
	}
}

static void consume(struct gw_analysis *a, uint64_t to)
{
	if (to <= a->consumed)
		return;
	for (size_t i = 0; i < a->n_accel; i++) {
		struct accel *c = &a->acc[i];
		const float *p = gw_cot_history(a->cot, i, a->consumed, to);

		if (!p)
			continue;
		size_t n = (size_t)(to - a->consumed);

		gw_metrics_moments_add(&c->seg[a->cur_seg].mom, p, n);
		if (a->sweeping)
			gw_metrics_moments_add(&c->sw.mom, p, n);
		while (n) {
			size_t take = VFRAME - c->vfill < n ? VFRAME - c->vfill : n;

			memcpy(c->vframe + c->vfill, p, take * sizeof(float));
			c->vfill += take;
			p += take;
			n -= take;
			if (c->vfill == VFRAME) {
				velocity_frame(a, c);
				c->vfill = 0;
			}
		}
	}
	a->consumed = to;
}

/* The time samples are consumed lazily: an angle sample passes a few dozen of them, and the
 * moments and velocity frames run far faster over the long runs between the events
 * that change where they go (a segment, a block, a sweep, an epoch), before each of which
 * this is called. The values are those of consuming every angle sample's run at once, but
 * for the rounding of the moments' sums. */
static void consume_pending(struct gw_analysis *a)
{
	consume(a, a->consume_to);
}

static void feature(struct gw_analysis *a, const char *prefix, const char *name, double v,
		    const char *unit)
{
	struct gw_feature *f = &a->feat[a->n_feat++];

	if (prefix)
		snprintf(f->name, sizeof f->name, "%.31s.%.24s", prefix, name);
	else
		snprintf(f->name, sizeof f->name, "%.40s", name);
	f->value = v;
	f->unit = unit;
}

static void accel_block(struct gw_analysis *a, struct accel *c, double rpm)
{
	struct gw_accel_result *r = &c->r;
	const size_t nb = a->cur_len / 2 + 1, sc = (size_t)a->spr_c;
	const double bpo = (double)a->cur_revs, cpr = a->carrier_per_ref;
	const struct gw_gearbox *g = &a->gearbox;

	(void)rpm;
	memset(r, 0, sizeof *r);
	r->name = c->cfg->name;
	r->channel = c->cfg->channel;
	gw_metrics_time_stats(&c->mom, &r->time);
	r->time.mean *= c->scale;
	r->time.rms *= c->scale;
	r->time.peak *= c->scale;
	r->velocity_rms_mm_s = c->vel_frames ? 1000 * sqrt(c->vel_ms_sum / (double)c->vel_frames) : 0;
	r->n_freq_bins = VFRAME / 2 + 1;
	r->freq_step_hz = a->rate_hz / VFRAME;
	for (size_t i = 0; i < r->n_freq_bins; i++)
		c->freq_amp[i] = c->vel_frames ? sqrt(c->freq_pow[i] / (double)c->vel_frames) : 0;
	r->freq_amp = c->freq_amp;

	gw_ospec_amplitude(a->cur_ospec, c->block, c->order_amp);
	r->n_order_bins = nb;
	r->order_amp = c->order_amp;
	double lo[GW_ANALYSIS_TOP_LINES], la[GW_ANALYSIS_TOP_LINES];

	r->n_lines = gw_ospec_top_lines(c->order_amp, nb, bpo, 0.5, GW_ANALYSIS_TOP_LINES, lo, la);
	for (size_t i = 0; i < r->n_lines; i++)
		r->line[i] = (struct gw_order_line){ lo[i], la[i] };

	/* carrier TSA */
	r->has_tsa = a->cur_crevs >= 2;
	if (r->has_tsa) {
		if (a->o.ref == GW_SHAFT_CARRIER) {
			gw_tsa_average(c->block, sc, a->cur_crevs, c->tsa);
		} else {
			double step = (double)a->spr / (cpr * (double)sc);

			gw_cot_resample_fixed(c->block, a->cur_len, 0, step, a->tsa_in,
					      a->cur_crevs * sc);
			gw_tsa_average(a->tsa_in, sc, a->cur_crevs, c->tsa);
		}
		gw_tsa_signals(a->tsa, c->tsa, c->reg, c->res, c->dif, c->tsa_amp);
		double var;

		gw_metrics_central_moment(c->res, sc, 2, &var);
		c->res_var_sum += var;
		c->res_var_n++;
		gw_metrics_gear(c->tsa, c->reg, c->res, c->dif, c->tsa_amp, sc, g->zr, a->o.n_sidebands,
				c->res_var_sum / (double)c->res_var_n, &r->gear);
		r->tsa_len = sc;
		r->tsa = c->tsa;
		r->regular = c->reg;
		r->residual = c->res;
		r->difference = c->dif;
	}
	if (a->planets && a->cur_crevs >= 2) {
		struct gw_tsa_planet_opts po = { .zs = g->zs, .zp = g->zp, .zr = g->zr,
						 .n_planets = g->n_planets,
						 .sensor_rev = c->cfg->angle_deg / 360.0,
						 .spr_out = a->planet_len };
		int e = gw_tsa_planets(c->block, (size_t)a->spr, a->cur_crevs, &po,
				       c->planet_avg, NULL, a->planet_work);

		po.spr_out = a->sun_len;
		if (e == 0)
			e = gw_tsa_planets(c->block, (size_t)a->spr, a->cur_crevs, &po, NULL,
					   c->sun_avg, a->planet_work);
		r->has_planets = e == 0;
		r->n_planets = g->n_planets;
		r->planet_len = a->planet_len;
		r->sun_len = a->sun_len;
		r->planet_avg = c->planet_avg;
		r->sun_avg = c->sun_avg;
	}
	/* the families on the rectangular spectrum: leakage-free for lines on bins (metrics.h) */
	gw_ospec_amplitude_rect(a->cur_ospec, c->block, c->order_rect);
	r->order_amp_rect = c->order_rect;
	const struct gw_family_spectrum fs = { .hann = c->order_amp, .rect = c->order_rect,
					       .n_bins = nb, .bins_per_order = bpo,
					       .ref_per_carrier = cpr };
	struct gw_mesh_lines ml;

	gw_metrics_families_read(g, &fs, a->o.n_mesh_harmonics, a->o.n_sidebands, r->gear.tsa_rms,
				 &ml, r->family);
	memcpy(r->mesh_amp, ml.gmf_amp, sizeof r->mesh_amp);
	memcpy(r->mesh_ref_amp, ml.ref_amp, sizeof r->mesh_ref_amp);
	memcpy(r->mesh_ref_order, ml.ref_order, sizeof r->mesh_ref_order);

	/* envelope of the mesh region: half the mesh order up to the analysed maximum */
	gw_ospec_envelope(a->cur_ospec, c->block, bpo, 0.5 * g->zr * cpr, a->max_order, c->env_amp);
	static const char *const what[3] = { "sun", "planet", "ring" };
	const double fault[3] = { a->kin.orders_carrier.sun_fault, a->kin.orders_carrier.planet_fault,
				  a->kin.orders_carrier.ring_fault };

	for (int f = 0; f < 3; f++)
		for (int h = 1; h <= 3; h++) {
			struct gw_env_line *e = &r->env[f * 3 + h - 1];
			double o, v;

			e->what = what[f];
			e->harmonic = h;
			e->order = fault[f] * h * cpr;
			if (gw_ospec_peak(c->env_amp, nb, bpo, e->order, 0.5 / bpo, &o, &v) == 0)
				e->amp = v;
		}
}

static void accel_features(struct gw_analysis *a, const struct accel *c)
{
	const struct gw_accel_result *r = &c->r;
	const char *p = c->cfg->name;
	char name[24];

	feature(a, p, "rms", r->time.rms, "m/s^2");
	feature(a, p, "peak", r->time.peak, "m/s^2");
	feature(a, p, "crest", r->time.crest, "");
	feature(a, p, "kurtosis", r->time.kurtosis, "");
	feature(a, p, "vel_rms", r->velocity_rms_mm_s, "mm/s");
	for (int m = 0; m < a->o.n_mesh_harmonics; m++) {
		snprintf(name, sizeof name, "mesh%d_amp", m + 1);
		feature(a, p, name, r->mesh_amp[m], "m/s^2");
		snprintf(name, sizeof name, "mesh%d_ref_amp", m + 1);
		feature(a, p, name, r->mesh_ref_amp[m], "m/s^2");
	}
	if (r->has_tsa) {
		feature(a, p, "fm0", r->gear.fm0, "");
		feature(a, p, "fm4", r->gear.fm4, "");
		feature(a, p, "na4", r->gear.na4, "");
		feature(a, p, "m6a", r->gear.m6a, "");
		feature(a, p, "m8a", r->gear.m8a, "");
		feature(a, p, "er", r->gear.er, "");
		feature(a, p, "ser", r->gear.ser, "");
		feature(a, p, "si", r->gear.si, "m/s^2");
		feature(a, p, "tsa_rms", r->gear.tsa_rms, "m/s^2");
		feature(a, p, "residual_rms", r->gear.residual_rms, "m/s^2");
		feature(a, p, "difference_rms", r->gear.difference_rms, "m/s^2");
	}
	for (int f = 0; f < GW_FAMILY_COUNT; f++) {
		const char *fn = gw_family_name((enum gw_family)f);

		snprintf(name, sizeof name, "sb_%s_db", fn);
		feature(a, p, name, r->family[f].db_re_mesh, "dB");
		snprintf(name, sizeof name, "sb_%s_tsa_db", fn);
		feature(a, p, name, r->family[f].db_re_tsa, "dB");
		snprintf(name, sizeof name, "sb_%s_excl_db", fn);
		feature(a, p, name, r->family[f].excl_db_re_mesh, "dB");
	}
	for (int f = 0; f < 3; f++) {
		snprintf(name, sizeof name, "env_%s", r->env[f * 3].what);
		feature(a, p, name, r->env[f * 3].amp, "m/s^2");
	}
}

/* The block's totals from its n_seg hops, and its angle samples in order in c->block. */
static void gather_block(struct gw_analysis *a)
{
	const size_t vb = VFRAME / 2 + 1, first = a->cur_seg + 1 < a->n_seg ? a->cur_seg + 1 : 0;

	a->t_start = a->seg_t0[first];
	a->rps_min = a->seg_rmin[first];
	a->rps_max = a->seg_rmax[first];
	double ls[5] = { 0 };

	for (size_t k = 0; k < a->n_seg; k++)
		for (int q = 0; q < 5; q++)
			ls[q] += a->seg_ls[k][q];
	const double den = ls[0] * ls[4] - ls[1] * ls[1];

	a->block_slope = den > 0 ? (ls[0] * ls[3] - ls[1] * ls[2]) / den : 0;
	for (size_t k = 0; k < a->n_seg; k++) {
		if (a->seg_rmin[k] < a->rps_min)
			a->rps_min = a->seg_rmin[k];
		if (a->seg_rmax[k] > a->rps_max)
			a->rps_max = a->seg_rmax[k];
	}
	for (size_t i = 0; i < a->n_accel; i++) {
		struct accel *c = &a->acc[i];

		gw_metrics_moments_init(&c->mom);
		c->vel_ms_sum = 0;
		c->vel_frames = 0;
		memset(c->freq_pow, 0, vb * sizeof(double));
		for (size_t k = 0; k < a->n_seg; k++) {
			const struct seg_acc *g = &c->seg[k];

			gw_metrics_moments_merge(&c->mom, &g->mom);
			c->vel_ms_sum += g->vel_ms_sum;
			c->vel_frames += g->vel_frames;
			for (size_t b = 0; b < vb; b++)
				c->freq_pow[b] += g->freq_pow[b];
		}
		if (c->ring) {
			/* the oldest sample is at wpos */
			memcpy(c->block, c->ring + a->wpos, (a->block_len - a->wpos) * sizeof(float));
			memcpy(c->block + (a->block_len - a->wpos), c->ring, a->wpos * sizeof(float));
		}
	}
}

/* The block's operating state from its own speed, by the rule of the levels' (levels.h) with
 * the block as the dwell: stopped under stopped_rpm, steady when max - min is within
 * steady_band_pct of the mean, runup / coastdown when the least-squares slope reaches
 * ramp_rpm_per_s, varying otherwise. */
static enum gw_opstate block_state(const struct gw_analysis *a, const struct gw_analysis_result *r)
{
	if (r->rpm_mean < a->o.stopped_rpm)
		return GW_OPSTATE_STOPPED;
	if (r->rpm_max - r->rpm_min <= 0.01 * a->o.steady_band_pct * r->rpm_mean)
		return GW_OPSTATE_STEADY;
	if (r->rpm_per_s >= a->o.ramp_rpm_per_s)
		return GW_OPSTATE_RUNUP;
	if (r->rpm_per_s <= -a->o.ramp_rpm_per_s)
		return GW_OPSTATE_COASTDOWN;
	return GW_OPSTATE_VARYING;
}

static void finish_block(struct gw_analysis *a, double t_end, bool sweep)
{
	struct gw_analysis_result res;
	const double k60 = 60 * a->input_per_ref;

	if (!sweep)
		gather_block(a);

	memset(&res, 0, sizeof res);
	res.block = a->block_seq++;
	res.t_start_s = a->t_start;
	res.t_end_s = t_end;
	res.ref = a->o.ref;
	res.ref_revs = (double)a->cur_revs;
	res.carrier_revs = (double)a->cur_revs * a->carrier_per_ref;
	/* mean speed: revolutions over time, the block spans block_len - 1 angle steps */
	res.rpm_mean = t_end > a->t_start ? k60 * (double)(a->cur_len - 1) / a->spr /
						    (t_end - a->t_start)
					  : 0;
	res.rpm_min = k60 * a->rps_min;
	res.rpm_max = k60 * a->rps_max;
	res.order_step = 1.0 / (double)a->cur_revs;
	res.rpm_per_s = k60 * a->block_slope;
	res.state = block_state(a, &res);
	gw_tacho_stats(a->tacho, &res.tacho);
	res.speed_source = a->src;
	res.gaps = a->gaps;
	res.dropped_blocks = a->dropped;
	a->n_feat = 0;
	feature(a, NULL, "rpm_mean", res.rpm_mean, "rpm");
	feature(a, NULL, "rpm_min", res.rpm_min, "rpm");
	feature(a, NULL, "rpm_max", res.rpm_max, "rpm");
	feature(a, NULL, "tacho_missing", (double)res.tacho.missing, "");
	feature(a, NULL, "tacho_extra", (double)res.tacho.extra, "");
	feature(a, NULL, "gaps", (double)res.gaps, "");
	for (size_t i = 0; i < a->n_accel; i++) {
		accel_block(a, &a->acc[i], res.rpm_mean);
		a->results[i] = a->acc[i].r;
		accel_features(a, &a->acc[i]);
	}
	res.n_accel = a->n_accel;
	res.accel = a->results;
	res.n_features = a->n_feat;
	res.features = a->feat;
	if (a->o.on_result)
		a->o.on_result(&res, a->o.user);
}

static void map_sample(struct gw_analysis *a, float v, double t_s)
{
	if (!a->mspec)
		return;
	if (a->map_fill == 0)
		a->map_t0 = t_s;
	a->map_buf[a->map_fill++] = v;
	if (a->map_fill < a->map_len)
		return;
	struct gw_analysis_map_row row = { .t_start_s = a->map_t0, .t_end_s = t_s,
					   .n_bins = a->map_len / 2 + 1,
					   .order_step = (double)a->spr / (double)a->map_len,
					   .amp = a->map_amp };

	row.rpm = t_s > a->map_t0 ? 60 * a->input_per_ref * (double)(a->map_len - 1) / a->spr /
					    (t_s - a->map_t0)
				  : 0;
	gw_ospec_amplitude(a->mspec, a->map_buf, a->map_amp);
	if (a->o.on_map)
		a->o.on_map(&row, a->o.user);
	a->map_fill = 0;
}

/* Angle samples that no result has covered yet: a block being built, or a hop after one. */
static bool partial(const struct gw_analysis *a)
{
	return a->seg_fill || (a->n_done && a->n_done < a->n_seg);
}

/* The input rpm between the tacho's last two accepted pulses, NaN. */
static double tacho_rpm(const struct gw_analysis *a)
{
	double t0, t1, r0, r1;

	if (gw_tacho_knot(a->tacho, 0, &t1, &r1) < 0 || gw_tacho_knot(a->tacho, 1, &t0, &r0) < 0 ||
	    !(t1 > t0))
		return NAN;
	return 60 * a->input_per_ref * (r1 - r0) / (t1 - t0);
}

/* The tacho's health and the source of the angle, at a chunk's end (docs/theory.md §5). */
static void update_speed(struct gw_analysis *a)
{
	const double now = (double)a->pushed / a->rate_hz;
	struct gw_analysis_speed *sp = &a->sp;
	struct gw_tacho_stats st;

	gw_tacho_stats(a->tacho, &st);
	if (st.pulses != a->seen_pulses) {
		a->seen_pulses = st.pulses;
		a->last_pulse_s = now;
	}
	if (!(now - a->win_t0 < 0.5)) {
		const uint64_t p = st.pulses - a->win_pulses, acc = st.accepted - a->win_accepted;

		/* chatter: many pulses, most of them rejected */
		a->win_noisy = p >= 8 && 2 * acc < p;
		a->win_pulses = st.pulses;
		a->win_accepted = st.accepted;
		a->win_t0 = now;
	}
	double k0 = NAN, k1 = NAN, r0, r1;
	/* locked, with a pulse confirmed within 4.5 periods (the tacho fills at most three
	 * missing ones in a row): a tacho gone flat is not ok long before its timeout */
	const bool locked = isfinite(gw_tacho_known_until(a->tacho)) &&
			    gw_tacho_knot(a->tacho, 0, &k0, &r0) == 0 &&
			    gw_tacho_knot(a->tacho, 1, &k1, &r1) == 0 && now - k0 <= 4.5 * (k0 - k1);

	if (locked && !a->win_noisy) {
		sp->tacho = GW_TACHO_OK;
		sp->tacho_ok_s = k0;
		sp->tacho_rpm = tacho_rpm(a);
		if (isnan(a->ok_since_s))
			a->ok_since_s = now;
		a->bad_since_s = NAN;
	} else {
		sp->tacho = !(now - a->last_pulse_s < 1.0) ? GW_TACHO_FLAT : GW_TACHO_NOISE;
		a->ok_since_s = NAN;
		if (isnan(a->bad_since_s))
			a->bad_since_s = now;
	}
	if (a->tl) {
		/* the tacho's speed, ok for a second (a chattering tacho locks on noise now and
		 * then), seeds the tracker and keeps it honest; measuring the fallback, only until
		 * it has locked once */
		if (sp->tacho == GW_TACHO_OK && now - a->ok_since_s >= 1 && isfinite(sp->tacho_rpm) &&
		    !(a->o.vibration_only && a->vib_seeded))
			gw_tacholess_hint(a->tl, sp->tacho_rpm);
		/* no tacho from the start: the configured speed, known within 3 %, seeds it */
		if (a->o.nominal_rpm > 0 && isnan(sp->tacho_ok_s) && !a->nominal_seeded && now >= 1) {
			gw_tacholess_seed(a->tl, a->o.nominal_rpm, 0.03);
			a->nominal_seeded = true;
		}
		sp->vibration_locked = gw_tacholess_locked(a->tl);
		sp->vibration_rpm = gw_tacholess_rpm(a->tl);
		sp->vibration_snr_db = gw_tacholess_snr_db(a->tl);
		if (sp->vibration_locked)
			a->vib_seeded = true;
	}
	sp->stopped = sp->tacho == GW_TACHO_FLAT && !sp->vibration_locked &&
		      !(sp->tacho_rpm >= 2 * a->o.stopped_rpm);
	enum gw_speed_source want = a->src;
	const bool vib = a->tl && sp->vibration_locked;

	if (a->o.vibration_only)
		want = vib ? GW_SPEED_VIBRATION : GW_SPEED_NONE;
	else if (a->src == GW_SPEED_VIBRATION)
		want = (sp->tacho == GW_TACHO_OK && now - a->ok_since_s >= 1) || !vib
			       ? GW_SPEED_TACHO : GW_SPEED_VIBRATION;
	else if (vib && a->o.fallback == GW_FALLBACK_VIBRATION && sp->tacho != GW_TACHO_OK &&
		 !(now - a->bad_since_s < 0.5))
		want = GW_SPEED_VIBRATION;
	if (want != a->src) {
		if (partial(a))
			a->dropped++;
		start_block(a);
		a->map_fill = 0;
		gw_cot_restart(a->cot);
		a->src = want;
	}
	/* the angle the order tracking does not read keeps only what a switch needs: a switch
	 * starts the tracking at its oldest knot, which must be inside the input history */
	const double keep = now - 0.5 * a->o.history_s;

	if (a->src != GW_SPEED_TACHO)
		gw_tacho_release(a->tacho, keep);
	if (a->tl && a->src != GW_SPEED_VIBRATION)
		gw_tacho_release(gw_tacholess_tacho(a->tl), keep);
	/* on the tacho's angle while it is not ok, nothing is tracked: none */
	sp->source = a->src == GW_SPEED_TACHO && sp->tacho != GW_TACHO_OK ? GW_SPEED_NONE : a->src;
	sp->rpm = sp->source == GW_SPEED_TACHO ? sp->tacho_rpm
		  : sp->source == GW_SPEED_VIBRATION ? sp->vibration_rpm : NAN;
}

void gw_analysis_speed(const struct gw_analysis *a, struct gw_analysis_speed *out)
{
	*out = a->sp;
}

/* The sweep block's accumulators start empty with the next angle sample. */
static void start_sweep_block(struct gw_analysis *a)
{
	a->sw_fill = 0;
	memset(a->sw_ls, 0, sizeof a->sw_ls);
	for (size_t i = 0; i < a->n_accel; i++) {
		struct accel *c = &a->acc[i];

		gw_metrics_moments_init(&c->sw.mom);
		c->sw.vel_ms_sum = 0;
		c->sw.vel_frames = 0;
		memset(c->sw.freq_pow, 0, (VFRAME / 2 + 1) * sizeof(double));
	}
}

/* The last sw_fill angle samples (size_revs[k] revolutions) as a block. */
static void finish_sweep_block(struct gw_analysis *a, size_t k, double t_end)
{
	const size_t m = a->sw_fill, L = a->block_len, from = (a->wpos + L - m) % L;
	const double den = a->sw_ls[0] * a->sw_ls[4] - a->sw_ls[1] * a->sw_ls[1];

	a->cur_len = m;
	a->cur_revs = a->size_revs[k];
	a->cur_crevs = (size_t)floor((double)a->cur_revs * a->carrier_per_ref + 1e-9);
	a->cur_ospec = a->size_ospec[k];
	a->t_start = a->sw_t0;
	a->rps_min = a->sw_rmin;
	a->rps_max = a->sw_rmax;
	a->block_slope = den > 0 ? (a->sw_ls[0] * a->sw_ls[3] - a->sw_ls[1] * a->sw_ls[2]) / den
				 : 0;
	for (size_t i = 0; i < a->n_accel; i++) {
		struct accel *c = &a->acc[i];
		const size_t first = L - from < m ? L - from : m;

		c->mom = c->sw.mom;
		c->vel_ms_sum = c->sw.vel_ms_sum;
		c->vel_frames = c->sw.vel_frames;
		memcpy(c->freq_pow, c->sw.freq_pow, (VFRAME / 2 + 1) * sizeof(double));
		memcpy(c->block, c->ring + from, first * sizeof(float));
		memcpy(c->block + first, c->ring, (m - first) * sizeof(float));
	}
	finish_block(a, t_end, true);
	a->cur_len = a->block_len;
	a->cur_revs = a->block_revs;
	a->cur_crevs = a->carrier_revs;
	a->cur_ospec = a->ospec;
	start_sweep_block(a);
}

/* Whether the speed sweeps now: the least-squares slope of the last state_dwell_s of it (a
 * point every 0.1 s) at least ramp_rpm_per_s, up or down (levels.h's runup / coastdown). */
static bool sweep_detect(struct gw_analysis *a, double t, double rps)
{
	const size_t last = (a->st_head + SLOPE_PTS - 1) % SLOPE_PTS;

	if (a->st_n && t - a->st_t[last] < 0.1)
		return a->sweeping;
	a->st_t[a->st_head] = t;
	a->st_v[a->st_head] = rps;
	a->st_head = (a->st_head + 1) % SLOPE_PTS;
	if (a->st_n < SLOPE_PTS)
		a->st_n++;
	double n = 0, st = 0, sv = 0, stv = 0, stt = 0;
	const double dwell = fmin(a->o.state_dwell_s, 0.1 * (SLOPE_PTS - 2));

	for (size_t i = 0; i < a->st_n; i++) {
		const double x = a->st_t[i] - t, y = a->st_v[i];

		if (x < -dwell)
			continue;
		n++;
		st += x;
		sv += y;
		stv += x * y;
		stt += x * x;
	}
	const double den = n * stt - st * st;

	if (n < 0.8 * dwell / 0.1 || !(den > 0))
		return false;
	const double slope = 60 * a->input_per_ref * (n * stv - st * sv) / den;

	return fabs(slope) >= a->o.ramp_rpm_per_s;
}

/* An angle sample during or at the edge of a sweep (docs/theory.md §5, "Blocks that follow
 * the machine"): a sweep begins when the speed's slope reaches ramp_rpm_per_s (the block in
 * progress is dropped, counted: its speed spans more than a bin); then blocks end to end, each
 * ended at the first of the allowed sizes (whole fractions of the block, >= 2 carrier
 * revolutions) past which its speed range would outgrow sweep_bin_rpm, at the whole block at
 * the latest; the sweep ends at the first allowed size after the slope fell below. */
static void sweep_sample(struct gw_analysis *a, const struct gw_cot_sample *cs)
{
	const bool now = sweep_detect(a, cs->t_s, cs->rev_per_s);

	if (!a->sweeping) {
		if (!now)
			return;
		consume_pending(a);
		if (partial(a))
			a->dropped++;
		start_block(a);
		a->sweeping = true;
		start_sweep_block(a);
		return; /* from the next sample on */
	}
	if (a->sw_fill++ == 0) {
		a->sw_t0 = cs->t_s;
		a->sw_rmin = a->sw_rmax = cs->rev_per_s;
	}
	if (cs->rev_per_s < a->sw_rmin)
		a->sw_rmin = cs->rev_per_s;
	if (cs->rev_per_s > a->sw_rmax)
		a->sw_rmax = cs->rev_per_s;
	a->sw_ls[0] += 1;
	a->sw_ls[1] += cs->t_s;
	a->sw_ls[2] += cs->rev_per_s;
	a->sw_ls[3] += cs->t_s * cs->rev_per_s;
	a->sw_ls[4] += cs->t_s * cs->t_s;
	for (size_t k = 0; k < a->n_sizes; k++) {
		if (a->sw_fill != a->size_revs[k] * (size_t)a->spr)
			continue;
		const double k60 = 60 * a->input_per_ref, range = k60 * (a->sw_rmax - a->sw_rmin);
		const bool last = k + 1 == a->n_sizes;
		/* the range grows about in proportion to the length */
		const double next = last ? INFINITY
					 : range * (double)a->size_revs[k + 1] / (double)a->size_revs[k];

		if (last || next > a->o.sweep_bin_rpm || !now) {
			consume_pending(a);
			finish_sweep_block(a, k, cs->t_s);
			if (!now) {
				a->sweeping = false;
				start_block(a);
			}
		}
		break;
	}
}

static void drain(struct gw_analysis *a)
{
	size_t n;

	struct gw_tacho *t = a->src == GW_SPEED_TACHO ? a->tacho
			     : a->src == GW_SPEED_VIBRATION ? gw_tacholess_tacho(a->tl) : NULL;

	while (t && (n = gw_cot_run(a->cot, t, a->ybuf, a->sbuf, STAGE)) > 0) {
		for (size_t s = 0; s < n; s++) {
			const struct gw_cot_sample *cs = &a->sbuf[s];

			if (cs->k == 0) {
				/* a new epoch: whatever was being built is lost */
				consume_pending(a);
				if (partial(a))
					a->dropped++;
				start_block(a);
				a->map_fill = 0;
				a->consumed = a->consume_to = cs->consumed;
				a->st_n = 0;
				if (a->sweeping) {
					a->sweeping = false;
					if (a->sw_fill)
						a->dropped++;
				}
			}
			if (a->seg_fill == 0) {
				a->seg_t0[a->cur_seg] = cs->t_s;
				a->seg_rmin[a->cur_seg] = a->seg_rmax[a->cur_seg] = cs->rev_per_s;
			}
			if (cs->consumed > a->consume_to)
				a->consume_to = cs->consumed;
			const size_t at = a->acc[0].ring ? a->wpos : a->fill;

			for (size_t i = 0; i < a->n_accel; i++) {
				struct accel *c = &a->acc[i];

				(c->ring ? c->ring : c->block)[at] =
					(float)(a->ybuf[s * a->n_accel + i] * c->scale);
			}
			map_sample(a, (a->acc[0].ring ? a->acc[0].ring : a->acc[0].block)[at],
				   cs->t_s);
			double *ls = a->seg_ls[a->cur_seg];

			ls[0] += 1;
			ls[1] += cs->t_s;
			ls[2] += cs->rev_per_s;
			ls[3] += cs->t_s * cs->rev_per_s;
			ls[4] += cs->t_s * cs->t_s;
			if (cs->rev_per_s < a->seg_rmin[a->cur_seg])
				a->seg_rmin[a->cur_seg] = cs->rev_per_s;
			if (cs->rev_per_s > a->seg_rmax[a->cur_seg])
				a->seg_rmax[a->cur_seg] = cs->rev_per_s;
			if (++a->wpos == a->block_len)
				a->wpos = 0;
			if (a->fill < a->block_len)
				a->fill++;
			if (a->n_sizes) {
				const bool was = a->sweeping;

				sweep_sample(a, cs);
				if (a->sweeping || was)
					continue;
			}
			if (++a->seg_fill < a->hop_len)
				continue;
			consume_pending(a);
			/* a hop complete: a block once n_seg of them are */
			if (a->n_done < a->n_seg)
				a->n_done++;
			if (a->n_done == a->n_seg)
				finish_block(a, cs->t_s, false);
			if (a->n_seg == 1) {
				start_block(a);
			} else {
				a->cur_seg = a->cur_seg + 1 < a->n_seg ? a->cur_seg + 1 : 0;
				start_seg(a);
			}
		}
		/* the ring keeps a few seconds: consume before the next batch */
		consume_pending(a);
	}
}

int gw_analysis_push(struct gw_analysis *a, const float *x, size_t frames, size_t n_channels)
{
	if ((long)n_channels <= a->max_channel)
		return -EINVAL;
	while (frames) {
		size_t n = CHUNK - (size_t)(a->pushed % CHUNK);

		if (n > frames)
			n = frames;
		if (a->tacho_channel >= 0)
			gw_tacho_push(a->tacho, x + a->tacho_channel, n, n_channels);
		else
			gw_tacho_advance(a->tacho, (double)(a->pushed + n - 1) / a->rate_hz);
		if (a->tl)
			gw_tacholess_push(a->tl, x + a->map[0], n, n_channels);
		gw_cot_push(a->cot, x, n, n_channels, a->map);
		a->pushed += n;
		x += n * n_channels;
		frames -= n;
		/* only at chunk ends, so that the work done does not depend on the push sizes */
		if (a->pushed % CHUNK == 0) {
			update_speed(a);
			drain(a);
		}
	}
	return 0;
}

void gw_analysis_push_pulses(struct gw_analysis *a, const double *times_s, size_t n)
{
	gw_tacho_push_pulses(a->tacho, times_s, n);
}

void gw_analysis_push_angle(struct gw_analysis *a, double t_s, double revs)
{
	gw_tacho_push_angle(a->tacho, t_s, revs);
}

void gw_analysis_flush(struct gw_analysis *a)
{
	drain(a);
}

void gw_analysis_gap(struct gw_analysis *a)
{
	drain(a);
	gw_tacho_reset(a->tacho);
	if (a->tl)
		gw_tacholess_reset(a->tl);
	gw_cot_reset(a->cot);
	if (partial(a) || (a->sweeping && a->sw_fill))
		a->dropped++;
	a->sweeping = false;
	a->st_n = 0;
	start_block(a);
	a->map_fill = 0;
	a->gaps++;
}
