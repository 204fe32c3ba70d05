/* The streaming analysis end to end on analytic signals: sideband families, features, time
 * statistics, block-size invariance, gaps, the input-shaft reference. */
#include <errno.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>

#include "conf/config.h"
#include "dsp/analysis.h"
#include "dsp/metrics.h"
#include "signals.h"

#define MAX_FEATS 200

struct capture {
	int blocks;
	struct gw_analysis_result r;        /* first block; pointers not kept */
	struct gw_accel_result acc;
	struct gw_feature feat[MAX_FEATS];
	size_t n_feat;
	double freq_peak_hz;
	bool has_planets;
	size_t planet_len, sun_len;
	double planet_peak[3], sun_peak;
	int map_rows;
	double map_rpm_first, map_rpm_last, map_rpm_prev;
	bool map_rpm_monotone;
	double map_amp65_min, map_amp65_max;
};

static void on_result(const struct gw_analysis_result *r, void *user)
{
	struct capture *c = user;

	if (c->blocks++)
		return;
	c->r = *r;
	c->acc = r->accel[0];
	size_t best = 1;

	for (size_t i = 1; i < r->accel[0].n_freq_bins; i++)
		if (r->accel[0].freq_amp[i] > r->accel[0].freq_amp[best])
			best = i;
	c->freq_peak_hz = (double)best * r->accel[0].freq_step_hz;
	c->has_planets = r->accel[0].has_planets;
	if (c->has_planets) {
		c->planet_len = r->accel[0].planet_len;
		c->sun_len = r->accel[0].sun_len;
		for (int p = 0; p < 3; p++)
			for (size_t i = 0; i < c->planet_len; i++)
				if (fabs(r->accel[0].planet_avg[p * c->planet_len + i]) > c->planet_peak[p])
					c->planet_peak[p] = fabs(r->accel[0].planet_avg[p * c->planet_len + i]);
		for (size_t i = 0; i < c->sun_len; i++)
			if (fabs(r->accel[0].sun_avg[i]) > c->sun_peak)
				c->sun_peak = fabs(r->accel[0].sun_avg[i]);
	}
	c->n_feat = r->n_features < MAX_FEATS ? r->n_features : MAX_FEATS;
	memcpy(c->feat, r->features, c->n_feat * sizeof *c->feat);
}

static void on_map(const struct gw_analysis_map_row *row, void *user)
{
	struct capture *c = user;

	size_t bin = (size_t)lround(65 / row->order_step);
	double a65 = bin < row->n_bins ? row->amp[bin] : 0;

	if (!c->map_rows++) {
		c->map_rpm_first = row->rpm;
		c->map_rpm_monotone = true;
		c->map_amp65_min = c->map_amp65_max = a65;
	} else if (row->rpm <= c->map_rpm_prev) {
		c->map_rpm_monotone = false;
	}
	if (a65 < c->map_amp65_min)
		c->map_amp65_min = a65;
	if (a65 > c->map_amp65_max)
		c->map_amp65_max = a65;
	c->map_rpm_prev = row->rpm;
	c->map_rpm_last = row->rpm;
}

static void run_ext(const struct sig *s, enum gw_shaft ref, size_t chunk, double gap_at_s,
		    bool external, struct capture *c)
{
	struct gw_config cfg;
	struct gw_analysis_opts o;
	struct gw_analysis *a;
	size_t n = 0;
	float *x = sig_render(s, &n);

	assert_non_null(x);
	memset(c, 0, sizeof *c);
	sig_config(&cfg, s->ppr);
	if (s->tacho_on_carrier)
		cfg.tacho.shaft = GW_SHAFT_CARRIER;
	gw_analysis_opts_default(&o, NULL);
	o.ref = ref;
	o.on_result = on_result;
	o.on_map = on_map;
	o.map_revs = ref == GW_SHAFT_CARRIER ? 4 : 20;
	o.user = c;
	o.tacho = external ? GW_TACHO_EXTERNAL : GW_TACHO_ANALOG;
	struct gw_rig rig = gw_config_rig(&cfg);
	assert_int_equal(gw_analysis_new(&rig, s->fs, &o, &a), 0);
	if (external) {
		/* pulse p at input angle p / ppr: invert the quadratic of sig_theta_in */
		double acc = (s->rpm1 - s->rpm0) / s->dur_s / 60, v0 = s->rpm0 / 60;

		for (int p = 1; p < (int)(sig_theta_in(s, s->dur_s) * s->ppr); p++) {
			double th = (double)p / s->ppr;
			double tp = fabs(acc) < 1e-12 ? th / v0
						      : (-v0 + sqrt(v0 * v0 + 2 * acc * th)) / acc;

			gw_analysis_push_pulses(a, &tp, 1);
		}
	}
	size_t gap = gap_at_s > 0 ? (size_t)(gap_at_s * s->fs) : n + 1;

	for (size_t i = 0; i < n; i += chunk) {
		size_t k = i + chunk < n ? chunk : n - i;

		if (i <= gap && gap < i + k) {
			assert_int_equal(gw_analysis_push(a, x + 2 * i, gap - i, 2), 0);
			gw_analysis_gap(a);
			assert_int_equal(gw_analysis_push(a, x + 2 * gap, i + k - gap, 2), 0);
		} else {
			assert_int_equal(gw_analysis_push(a, x + 2 * i, k, 2), 0);
		}
	}
	gw_analysis_free(a);
	free(x);
}

static void run(const struct sig *s, enum gw_shaft ref, size_t chunk, double gap_at_s,
		struct capture *c)
{
	run_ext(s, ref, chunk, gap_at_s, false, c);
}

static const struct gw_feature *feat(const struct capture *c, const char *name)
{
	for (size_t i = 0; i < c->n_feat; i++)
		if (strcmp(c->feat[i].name, name) == 0)
			return &c->feat[i];
	fail_msg("no feature %s", name);
	return NULL;
}

static const struct gw_sideband_line *line(const struct gw_accel_result *a, enum gw_family f,
					   int m, int k)
{
	for (size_t i = 0; i < a->family[f].n_lines; i++)
		if (a->family[f].line[i].m == m && a->family[f].line[i].k == k &&
		    (f != GW_FAMILY_PLANET || a->family[f].line[i].j == 0))
			return &a->family[f].line[i];
	fail_msg("no line m %d k %d in %s", m, k, gw_family_name(f));
	return NULL;
}

/* Mesh line 65 (2 m/s^2) modulated 20 % at the planet-pass order 3, second mesh harmonic
 * 130 (1 m/s^2) modulated 30 % at the planet order Zr/Zp: sidebands d/2 of the carrier line,
 * i.e. -20 dB and -16.48 dB re the local mesh line, recovered within 0.2 dB. */
static void test_am_sidebands(void **state)
{
	struct sig s = { .fs = 51200, .rpm0 = 890, .rpm1 = 890, .dur_s = 18, .ppr = 1,
			 .n_lines = 2,
			 .line = { { .carrier_order = 65, .amp_ms2 = 2, .am_order = 3,
				     .am_depth = 0.2 },
				   { .carrier_order = 130, .amp_ms2 = 1, .am_order = 65.0 / 24,
				     .am_depth = 0.3, .phase = 0.4 } } };
	struct capture c;

	(void)state;
	run(&s, GW_SHAFT_CARRIER, 65536, 0, &c);
	assert_int_equal(c.blocks, 1);
	assert_float_equal(c.acc.mesh_amp[0], 2, 0.01);
	assert_float_equal(c.acc.mesh_amp[1], 1, 0.005);
	const double want_ring = 20 * log10(0.1), want_planet = 20 * log10(0.15);

	for (int k = -1; k <= 1; k += 2) {
		const struct gw_sideband_line *l = line(&c.acc, GW_FAMILY_RING, 1, k);

		print_message("ring m1 k%+d at %.4f: %.3f dB\n", k, l->carrier_order, l->db_re_mesh);
		assert_float_equal(l->carrier_order, 65 + 3 * k, 1e-12);
		assert_float_equal(l->db_re_mesh, want_ring, 0.2);
		l = line(&c.acc, GW_FAMILY_PLANET, 2, k);
		print_message("planet m2 k%+d at %.4f: %.3f dB\n", k, l->carrier_order, l->db_re_mesh);
		assert_float_equal(l->db_re_mesh, want_planet, 0.2);
	}
	/* an unmodulated family stays far down */
	assert_true(line(&c.acc, GW_FAMILY_SUN, 1, -1)->db_re_mesh < -60);
	assert_float_equal(feat(&c, "rpm_mean")->value, 890, 0.5);
	assert_true(strcmp(feat(&c, "ring_a.sb_planet_db")->unit, "dB") == 0);
	assert_float_equal(c.r.carrier_revs, 48, 1e-9);
}

/* One line: RMS A / sqrt 2, crest sqrt 2, kurtosis 1.5, ISO velocity RMS A / (2 pi f sqrt 2)
 * at the mesh frequency 190.45 Hz; the TSA holds it whole. */
static void test_time_features(void **state)
{
	struct sig s = { .fs = 51200, .rpm0 = 890, .rpm1 = 890, .dur_s = 18, .ppr = 1,
			 .n_lines = 1, .line = { { .carrier_order = 65, .amp_ms2 = 3 } } };
	struct capture c;
	const double f_mesh = 65 * 890 / 60.0 * 16 / 81;

	(void)state;
	run(&s, GW_SHAFT_CARRIER, 10000, 0, &c);
	assert_int_equal(c.blocks, 1);
	assert_float_equal(feat(&c, "ring_a.rms")->value, 3 / sqrt(2), 3e-3);
	assert_float_equal(feat(&c, "ring_a.crest")->value, sqrt(2), 2e-3);
	assert_float_equal(feat(&c, "ring_a.kurtosis")->value, 1.5, 2e-3);
	double vel = 1000 * 3 / (2 * M_PI * f_mesh * sqrt(2));

	print_message("velocity %.4f mm/s, expected %.4f\n", feat(&c, "ring_a.vel_rms")->value, vel);
	assert_float_equal(feat(&c, "ring_a.vel_rms")->value, vel, 0.02 * vel);
	assert_true(strcmp(feat(&c, "ring_a.vel_rms")->unit, "mm/s") == 0);
	assert_float_equal(feat(&c, "ring_a.tsa_rms")->value, 3 / sqrt(2), 3e-3);
	assert_float_equal(c.acc.line[0].order, 65, 1e-3);
	assert_float_equal(c.acc.line[0].amp, 3, 3e-3);
	/* frequency spectrum: the mesh line at 190.45 Hz */
	assert_float_equal(c.freq_peak_hz, f_mesh, c.acc.freq_step_hz);
	assert_true(c.map_rows > 5);
	assert_float_equal(c.map_rpm_first, 890, 1);
}

/* Gaussian noise only: FM4 of the difference signal near 3. */
static void test_gaussian_fm4(void **state)
{
	struct sig s = { .fs = 25600, .rpm0 = 890, .rpm1 = 890, .dur_s = 18, .ppr = 1,
			 .noise_ms2 = 1, .seed = 31337 };
	struct capture c;

	(void)state;
	run(&s, GW_SHAFT_CARRIER, 4096, 0, &c);
	assert_int_equal(c.blocks, 1);
	print_message("FM4 %.3f NA4 %.3f kurtosis %.3f\n", feat(&c, "ring_a.fm4")->value,
		      feat(&c, "ring_a.na4")->value, feat(&c, "ring_a.kurtosis")->value);
	assert_float_equal(feat(&c, "ring_a.fm4")->value, 3, 0.6);
	assert_float_equal(feat(&c, "ring_a.kurtosis")->value, 3, 0.05);
}

/* Blocks of 1, 333 and 1 M frames give identical features. */
static void test_block_invariance(void **state)
{
	struct sig s = { .fs = 12800, .rpm0 = 600, .rpm1 = 1100, .dur_s = 24, .ppr = 2,
			 .n_lines = 2, .noise_ms2 = 0.5,
			 .line = { { .carrier_order = 65, .amp_ms2 = 2, .am_order = 3, .am_depth = 0.3 },
				   { .carrier_order = 12.1875, .amp_ms2 = 0.4 } } };
	struct capture c0, c1, c2;

	(void)state;
	run(&s, GW_SHAFT_CARRIER, 1 << 20, 0, &c0);
	run(&s, GW_SHAFT_CARRIER, 1, 0, &c1);
	run(&s, GW_SHAFT_CARRIER, 333, 0, &c2);
	assert_true(c0.blocks >= 1);
	assert_int_equal(c0.blocks, c1.blocks);
	assert_int_equal(c0.blocks, c2.blocks);
	assert_int_equal(c0.n_feat, c1.n_feat);
	for (size_t i = 0; i < c0.n_feat; i++) {
		assert_string_equal(c0.feat[i].name, c1.feat[i].name);
		if (c0.feat[i].value != c1.feat[i].value || c0.feat[i].value != c2.feat[i].value)
			fail_msg("%s: %.17g / %.17g / %.17g", c0.feat[i].name, c0.feat[i].value,
				 c1.feat[i].value, c2.feat[i].value);
	}
}

/* Every block of a run, for the overlap test. */
#define MAX_BLOCKS 16
struct blocks {
	size_t n;
	double t_start[MAX_BLOCKS], t_end[MAX_BLOCKS], rpm[MAX_BLOCKS];
	size_t n_feat;
	struct gw_feature feat[MAX_BLOCKS][MAX_FEATS];
	double order_amp65[MAX_BLOCKS];
};

static void on_block(const struct gw_analysis_result *r, void *user)
{
	struct blocks *b = user;

	assert_true(b->n < MAX_BLOCKS);
	b->t_start[b->n] = r->t_start_s;
	b->t_end[b->n] = r->t_end_s;
	b->rpm[b->n] = r->rpm_mean;
	b->n_feat = r->n_features < MAX_FEATS ? r->n_features : MAX_FEATS;
	memcpy(b->feat[b->n], r->features, b->n_feat * sizeof *r->features);
	b->order_amp65[b->n] = r->accel[0].order_amp[(size_t)lround(65 / r->order_step)];
	b->n++;
}

static void run_blocks(const struct sig *s, double block, double hop, size_t chunk,
		       struct blocks *b)
{
	struct gw_config cfg;
	struct gw_analysis_opts o;
	struct gw_analysis *a;
	size_t n = 0;
	float *x = sig_render(s, &n);

	assert_non_null(x);
	memset(b, 0, sizeof *b);
	sig_config(&cfg, s->ppr);
	gw_analysis_opts_default(&o, NULL);
	o.block_carrier_revs = block;
	o.block_hop_carrier_revs = hop;
	o.on_result = on_block;
	o.user = b;
	struct gw_rig rig = gw_config_rig(&cfg);

	assert_int_equal(gw_analysis_new(&rig, s->fs, &o, &a), 0);
	for (size_t i = 0; i < n; i += chunk)
		assert_int_equal(gw_analysis_push(a, x + 2 * i, i + chunk < n ? chunk : n - i, 2), 0);
	gw_analysis_free(a);
	free(x);
}

/* Sweep blocks: a run-up 300 -> 1000 rpm in 30 s (23 rpm/s) with 48-revolution blocks, a
 * 100 rpm bin and sweep blocks down to 2 carrier revolutions. Once the slope is seen (3 s of speed) the blocks are shorter whole fractions
 * of 48 revolutions, end to end, each within 100 rpm, saying runup and their slope; a line at
 * carrier order 65 reads its 1.5 m/s^2 in each (whole revolutions: on a bin); the push sizes
 * change nothing. */
static struct blocks sweep_b;
static double sweep_range[MAX_BLOCKS], sweep_slope[MAX_BLOCKS], sweep_revs[MAX_BLOCKS];
static enum gw_opstate sweep_state[MAX_BLOCKS];

static void on_sweep_block(const struct gw_analysis_result *r, void *user)
{
	const size_t k = sweep_b.n;

	(void)user;
	assert_true(k < MAX_BLOCKS);
	sweep_range[k] = r->rpm_max - r->rpm_min;
	sweep_slope[k] = r->rpm_per_s;
	sweep_revs[k] = r->carrier_revs;
	sweep_state[k] = r->state;
	on_block(r, &sweep_b);
}

static void run_sweep(size_t chunk)
{
	struct sig s = { .fs = 12800, .rpm0 = 300, .rpm1 = 1000, .dur_s = 30, .ppr = 1,
			 .n_lines = 1, .line = { { 65, 1.5, 0.3, 0, 0 } } };
	struct gw_config cfg;
	struct gw_analysis_opts o;
	struct gw_analysis *a;
	size_t n = 0;
	float *x = sig_render(&s, &n);

	assert_non_null(x);
	memset(&sweep_b, 0, sizeof sweep_b);
	sig_config(&cfg, 1);
	gw_analysis_opts_default(&o, NULL);
	o.sweep_bin_rpm = 100;
	o.sweep_min_carrier_revs = 2;
	o.on_result = on_sweep_block;
	struct gw_rig rig = gw_config_rig(&cfg);

	assert_int_equal(gw_analysis_new(&rig, s.fs, &o, &a), 0);
	for (size_t i = 0; i < n; i += chunk)
		assert_int_equal(gw_analysis_push(a, x + 2 * i, i + chunk < n ? chunk : n - i, 2), 0);
	gw_analysis_free(a);
	free(x);
}

static void test_sweep_blocks(void **state)
{
	struct blocks first;

	(void)state;
	run_sweep(4096);
	first = sweep_b;
	assert_true(first.n >= 5);
	for (size_t k = 0; k < first.n; k++) {
		assert_true(sweep_range[k] <= 100);
		assert_int_equal(sweep_state[k], GW_OPSTATE_RUNUP);
		assert_true(fabs(sweep_slope[k] - 700.0 / 30) < 0.5);
		assert_true(sweep_revs[k] >= 2 && sweep_revs[k] < 48);
		assert_true(fmod(48, sweep_revs[k]) == 0);
		assert_true(fabs(first.order_amp65[k] - 1.5) < 0.01);
		if (k)
			assert_true(first.t_start[k] > first.t_end[k - 1] &&
				    first.t_start[k] - first.t_end[k - 1] < 0.01);
	}
	run_sweep(333);
	assert_int_equal(sweep_b.n, first.n);
	for (size_t k = 0; k < first.n; k++)
		assert_true(sweep_b.t_end[k] == first.t_end[k] &&
			    sweep_b.order_amp65[k] == first.order_amp65[k]);
}

/* Overlapping blocks: 8 carrier revolutions every 4. A block every hop once the first is
 * full; every other one, from the first, covers exactly the span of a block end to end,
 * with the same angle samples (its order spectrum to the bit) and the same time statistics
 * (summed by hop instead of at once: to 1e-12), velocity aside (its frames start again at
 * each hop); the others sit half way; the push sizes change nothing; a hop that does not divide the block
 * is refused. */
static void test_overlap(void **state)
{
	struct sig s = { .fs = 12800, .rpm0 = 890, .rpm1 = 890, .dur_s = 14, .ppr = 1,
			 .n_lines = 2, .noise_ms2 = 0.5,
			 .line = { { .carrier_order = 65, .amp_ms2 = 2, .am_order = 3, .am_depth = 0.3 },
				   { .carrier_order = 12.1875, .amp_ms2 = 0.4 } } };
	static struct blocks one, half, half1;

	(void)state;
	run_blocks(&s, 8, 0, 4096, &one);
	run_blocks(&s, 8, 4, 4096, &half);
	run_blocks(&s, 8, 4, 1, &half1);
	assert_true(one.n >= 4);
	assert_true(half.n == 2 * one.n - 1 || half.n == 2 * one.n);
	assert_int_equal(half1.n, half.n);
	const double hop_s = 4 / (890 / 60.0 * 16 / 81.0);

	for (size_t k = 0; k < one.n; k++) {
		const size_t j = 2 * k;

		if (!(half.t_start[j] == one.t_start[k] && half.t_end[j] == one.t_end[k]))
			fail_msg("block %zu: %.9f..%.9f end to end, %.9f..%.9f overlapping", k,
				 one.t_start[k], one.t_end[k], half.t_start[j], half.t_end[j]);
		assert_true(half.rpm[j] == one.rpm[k]);
		assert_true(half.order_amp65[j] == one.order_amp65[k]);
		for (size_t f = 0; f < one.n_feat; f++) {
			const struct gw_feature *a = &one.feat[k][f], *b = &half.feat[j][f];

			assert_string_equal(a->name, b->name);
			/* NA4 divides by the residual's variance averaged over every block so far,
			 * and there are twice as many */
			if (strstr(a->name, "vel_rms") || (k && strstr(a->name, ".na4")))
				continue;
			if (!(fabs(a->value - b->value) <= 1e-12 * fabs(a->value) + 1e-12))
				fail_msg("block %zu %s: %.17g end to end, %.17g overlapping", k,
					 a->name, a->value, b->value);
		}
	}
	for (size_t j = 0; j < half.n; j++) {
		if (j)
			assert_float_equal(half.t_start[j] - half.t_start[j - 1], hop_s, 1e-3);
		assert_float_equal(half.t_end[j] - half.t_start[j], 2 * hop_s, 1e-3);
		assert_true(half1.t_start[j] == half.t_start[j]);
		for (size_t f = 0; f < half.n_feat; f++)
			assert_true(half1.feat[j][f].value == half.feat[j][f].value);
	}

	struct gw_config cfg;
	struct gw_analysis_opts o;
	struct gw_analysis *a = NULL;
	struct gw_check ck;

	sig_config(&cfg, 1);
	struct gw_rig rig = gw_config_rig(&cfg);

	gw_analysis_opts_default(&o, NULL);
	o.block_carrier_revs = 8;
	o.block_hop_carrier_revs = 3;
	assert_int_equal(gw_analysis_new(&rig, s.fs, &o, &a), -EINVAL);
	cfg.analysis.block_carrier_revs = 8;
	cfg.analysis.block_hop_carrier_revs = 3;
	memset(&ck, 0, sizeof ck);
	assert_int_equal(gw_analysis_cfg_check(&cfg.analysis, &ck), -EINVAL);
	cfg.analysis.block_hop_carrier_revs = 0.5;
	assert_int_equal(gw_analysis_cfg_check(&cfg.analysis, &ck), 0);
	cfg.analysis.block_hop_carrier_revs = 0.25;
	assert_int_equal(gw_analysis_cfg_check(&cfg.analysis, &ck), -EINVAL);
}

/* A gap restarts tracking: the partial block is dropped and counted, the next one is right. */
static void test_gap(void **state)
{
	struct sig s = { .fs = 25600, .rpm0 = 890, .rpm1 = 890, .dur_s = 22, .ppr = 1,
			 .n_lines = 1, .line = { { .carrier_order = 65, .amp_ms2 = 1 } } };
	struct capture c;

	(void)state;
	run(&s, GW_SHAFT_CARRIER, 5000, 3.0, &c);
	assert_int_equal(c.blocks, 1);
	assert_int_equal(c.r.gaps, 1);
	assert_int_equal(c.r.dropped_blocks, 1);
	assert_true(c.r.t_start_s > 3.0);
	assert_float_equal(c.acc.mesh_amp[0], 1, 0.002);
	assert_float_equal(feat(&c, "gaps")->value, 1, 0);
}

/* Reference = input shaft: the mesh at 65 * 16/81 = 12.84 input orders, and the carrier TSA
 * (resampled from the input-shaft angle domain) still holds the mesh line. */
static void test_input_reference(void **state)
{
	struct sig s = { .fs = 25600, .rpm0 = 890, .rpm1 = 890, .dur_s = 18, .ppr = 1,
			 .n_lines = 1, .line = { { .carrier_order = 65, .amp_ms2 = 2 } } };
	struct capture c;

	(void)state;
	run(&s, GW_SHAFT_INPUT, 8192, 0, &c);
	assert_int_equal(c.blocks, 1);
	assert_int_equal(c.r.ref_revs, 243);
	assert_float_equal(c.acc.line[0].order, 65 * 16 / 81.0, 1e-3);
	assert_float_equal(c.acc.line[0].amp, 2, 0.01);
	assert_float_equal(c.acc.mesh_amp[0], 2, 0.01);
	assert_float_equal(feat(&c, "ring_a.tsa_rms")->value, sqrt(2), 0.01);
}

/* docs/theory.md §3's comb: the sun family's strongest lines for 65/16/3 are 60.94, 73.13,
 * 121.88, 134.06; the planet-pass comb is the multiples of 3 around 65. */
static void test_family_lines(void **state)
{
	struct gw_gearbox g;
	struct gw_sideband_line l[GW_FAMILY_MAX_LINES];
	const double sun[] = { 60.9375, 73.125, 121.875, 134.0625 }, pp[] = { 63, 66, 60, 69 };

	(void)state;
	gw_gearbox_default(&g);
	size_t n = gw_metrics_family_lines(&g, GW_FAMILY_SUN, 2, 2, l);

	assert_int_equal(n, 8);
	for (size_t i = 0; i < 4; i++) {
		bool found = false;

		for (size_t j = 0; j < n; j++)
			found |= fabs(l[j].carrier_order - sun[i]) < 1e-9;
		if (!found)
			fail_msg("sun line %.4f missing", sun[i]);
	}
	/* (m Zr + j - k) is a multiple of N for every sun line */
	for (size_t j = 0; j < n; j++)
		assert_int_equal(((l[j].m * 65 + l[j].j - l[j].k) % 3 + 3) % 3, 0);
	n = gw_metrics_family_lines(&g, GW_FAMILY_PP, 1, 2, l);
	assert_int_equal(n, 4);
	for (size_t i = 0; i < 4; i++) {
		bool found = false;

		for (size_t j = 0; j < n; j++)
			found |= fabs(l[j].carrier_order - pp[i]) < 1e-9;
		assert_true(found);
	}
	/* the planet comb at j = -1, 0, 1 for each k (the load-sharing path, metrics.h) */
	n = gw_metrics_family_lines(&g, GW_FAMILY_PLANET, 1, 1, l);
	assert_int_equal(n, 6);
	for (size_t i = 0; i < n; i++)
		assert_float_equal(l[i].carrier_order, 65 + l[i].k * 65.0 / 24 + l[i].j, 1e-12);
	assert_float_equal(l[4].carrier_order, 65 + 65.0 / 24, 1e-12);
	assert_int_equal(l[0].j, -1);
	assert_int_equal(l[2].j, 1);
}

/* Pulse timestamps from outside (a CAN counter) instead of the analog channel: same result. */
static void test_external_tacho(void **state)
{
	struct sig s = { .fs = 25600, .rpm0 = 890, .rpm1 = 890, .dur_s = 18, .ppr = 1,
			 .n_lines = 1, .line = { { .carrier_order = 65, .amp_ms2 = 2 } } };
	struct capture c;

	(void)state;
	run_ext(&s, GW_SHAFT_CARRIER, 4096, 0, true, &c);
	assert_int_equal(c.blocks, 1);
	assert_float_equal(c.acc.mesh_amp[0], 2, 0.002);
	assert_float_equal(feat(&c, "rpm_mean")->value, 890, 0.05);
}

/* Order map of a run-up 100 -> 1000 rpm: rows of rising rpm, the order-65 line at its
 * amplitude (2 m/s^2, within 0.1 dB) in every row. */
static void test_order_map(void **state)
{
	struct sig s = { .fs = 12800, .rpm0 = 100, .rpm1 = 1000, .dur_s = 40, .ppr = 1,
			 .n_lines = 1, .line = { { .carrier_order = 65, .amp_ms2 = 2 } } };
	struct capture c;

	(void)state;
	run(&s, GW_SHAFT_CARRIER, 4096, 0, &c);
	print_message("%d rows, %.1f .. %.1f rpm, amp %.5f .. %.5f\n", c.map_rows, c.map_rpm_first,
		      c.map_rpm_last, c.map_amp65_min, c.map_amp65_max);
	assert_true(c.map_rows > 10);
	assert_true(c.map_rpm_monotone);
	assert_true(c.map_rpm_first < 200 && c.map_rpm_last > 900);
	assert_float_equal(20 * log10(c.map_amp65_min / 2), 0, 0.1);
	assert_float_equal(20 * log10(c.map_amp65_max / 2), 0, 0.1);
}

/* A carrier tacho (1 pulse/rev at the reference mark) enables McFadden's planet averages:
 * a mesh line of 2 m/s^2 reappears in every planet's average; in the sun's it cancels, since
 * the three planets' windows see it at sun phases Zs p / 3 = 0, 1/3, 2/3. */
static void test_planet_averages(void **state)
{
	struct sig s = { .fs = 25600, .rpm0 = 890, .rpm1 = 890, .dur_s = 18, .ppr = 1,
			 .tacho_on_carrier = 1, .n_lines = 1,
			 .line = { { .carrier_order = 65, .amp_ms2 = 2 } } };
	struct capture c;

	(void)state;
	run(&s, GW_SHAFT_CARRIER, 4096, 0, &c);
	assert_int_equal(c.blocks, 1);
	assert_true(c.has_planets);
	assert_int_equal(c.planet_len, 256);
	assert_int_equal(c.sun_len, 128);
	for (int p = 0; p < 3; p++)
		assert_float_equal(c.planet_peak[p], 2, 0.1);
	assert_true(c.sun_peak < 0.05);
	assert_float_equal(c.acc.mesh_amp[0], 2, 0.01);
	/* the input tacho cannot give the carrier's phase: no planet averages */
	s.tacho_on_carrier = 0;
	run(&s, GW_SHAFT_CARRIER, 4096, 0, &c);
	assert_false(c.has_planets);
}

static void test_bad_args(void **state)
{
	struct gw_config cfg;
	struct gw_analysis_opts o;
	struct gw_analysis *a;
	float x[4] = { 0 };

	(void)state;
	sig_config(&cfg, 1);
	gw_analysis_opts_default(&o, NULL);
	cfg.n_sensors = 0;
	struct gw_rig rig = gw_config_rig(&cfg);
	assert_int_equal(gw_analysis_new(&rig, 51200, &o, &a), -EINVAL);
	sig_config(&cfg, 1);
	o.samples_per_rev = 100;
	rig = gw_config_rig(&cfg);
	assert_int_equal(gw_analysis_new(&rig, 51200, &o, &a), -EINVAL);
	o.samples_per_rev = 0;
	rig = gw_config_rig(&cfg);
	assert_int_equal(gw_analysis_new(&rig, 51200, &o, &a), 0);
	assert_int_equal(gw_analysis_push(a, x, 4, 1), -EINVAL);
	gw_analysis_free(a);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_am_sidebands),
		cmocka_unit_test(test_time_features),
		cmocka_unit_test(test_gaussian_fm4),
		cmocka_unit_test(test_block_invariance),
		cmocka_unit_test(test_gap),
		cmocka_unit_test(test_overlap),
		cmocka_unit_test(test_sweep_blocks),
		cmocka_unit_test(test_input_reference),
		cmocka_unit_test(test_family_lines),
		cmocka_unit_test(test_external_tacho),
		cmocka_unit_test(test_order_map),
		cmocka_unit_test(test_planet_averages),
		cmocka_unit_test(test_bad_args),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
