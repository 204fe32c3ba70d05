/* Order tracking and order spectrum: scale, run-up accuracy, block-size invariance. */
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
#include "dsp/cot.h"
#include "dsp/ospec.h"
#include "dsp/tacho.h"
#include "signals.h"

static double track_history_s = 10;

/* Track channel 0 of x (tacho on channel 1) to the carrier at spr samples/rev, pushing
 * chunk frames at a time; returns the angle samples (malloc'd), *m of them. */
static float *track(const float *x, size_t n, double fs, int ppr, int spr, size_t chunk,
		    size_t *m)
{
	struct gw_tacho_opts to;
	struct gw_tacho *t;
	struct gw_cot *c;
	struct gw_cot_opts co = { .rate_hz = fs, .n_channels = 1, .samples_per_rev = spr,
				  .max_order = 0.4 * spr,
				  .history_s = track_history_s };
	const int map[1] = { 0 };
	size_t cap = 1 << 20, got = 0;
	float *y = malloc(cap * sizeof(float));

	gw_tacho_opts_default(&to);
	to.rate_hz = fs;
	to.pulses_per_rev = ppr;
	to.ratio = SIG_CARRIER_PER_INPUT;
	assert_int_equal(gw_tacho_new(&to, &t), 0);
	assert_int_equal(gw_cot_new(&co, &c), 0);
	for (size_t i = 0; i < n; i += chunk) {
		size_t k = i + chunk < n ? chunk : n - i;

		gw_tacho_push(t, x + 2 * i + 1, k, 2);
		gw_cot_push(c, x + 2 * i, k, 2, map);
		got += gw_cot_run(c, t, y + got, NULL, cap - got);
	}
	gw_cot_free(c);
	gw_tacho_free(t);
	*m = got;
	return y;
}

/* A sine of peak 1 at carrier order 65 reads 1 at order 65 (0.01 dB), a line between bins
 * (order 10.3, 0.5) reads 0.5 at 10.3 after interpolation. Steady 890 rpm. */
static void test_unit_sine(void **state)
{
	struct sig s = { .fs = 51200, .rpm0 = 890, .rpm1 = 890, .dur_s = 15, .ppr = 1,
			 .n_lines = 2,
			 .line = { { .carrier_order = 65, .amp_ms2 = 9.80665 * 10 },
				   { .carrier_order = 10.3, .amp_ms2 = 9.80665 * 5 } } };
	size_t n, m;
	float *x = sig_render(&s, &n);
	float *y = track(x, n, s.fs, 1, 512, 4096, &m);
	const size_t revs = 32, len = revs * 512;
	struct gw_ospec *o;
	double *amp = malloc((len / 2 + 1) * sizeof(double)), po, pa;

	(void)state;
	/* 10 g -> 1 V with 100 mV/g */
	assert_true(m > len + 2048);
	assert_int_equal(gw_ospec_new(len, &o), 0);
	gw_ospec_amplitude(o, y + 1024, amp);
	assert_int_equal(gw_ospec_peak(amp, len / 2 + 1, revs, 65, 0.5, &po, &pa), 0);
	print_message("order %.6f amp %.6f\n", po, pa);
	assert_float_equal(po, 65, 1e-4);
	assert_float_equal(20 * log10(pa), 0, 0.01);
	assert_int_equal(gw_ospec_peak(amp, len / 2 + 1, revs, 10.3, 0.5, &po, &pa), 0);
	print_message("order %.6f amp %.6f\n", po, pa);
	assert_float_equal(po, 10.3, 2e-3);
	assert_float_equal(pa, 0.5, 0.005);
	/* nothing else: the floor between lines is far down */
	assert_true(amp[40 * revs] < 1e-3);
	gw_ospec_free(o);
	free(amp);
	free(x);
	free(y);
}

struct avg_ctx {
	struct gw_ospec_avg avg;
	double *power;
	size_t n_bins;
	double bins_per_order;
	int blocks;
	double rpm_min, rpm_max;
};

static void on_result(const struct gw_analysis_result *r, void *user)
{
	struct avg_ctx *c = user;

	if (!c->power) {
		c->n_bins = r->accel[0].n_order_bins;
		c->power = malloc(c->n_bins * sizeof(double));
		gw_ospec_avg_init(&c->avg, c->power, c->n_bins);
		c->bins_per_order = 1 / r->order_step;
		c->rpm_min = r->rpm_min;
	}
	gw_ospec_avg_add(&c->avg, r->accel[0].order_amp);
	c->rpm_max = r->rpm_max;
	c->blocks++;
}

/* Run-up 100 -> 1000 rpm: lines at carrier orders 65 and 12.1875 (the sun fault order) of
 * constant order amplitude are found within 0.01 order and 0.1 dB in the averaged order
 * spectrum. */
static void test_runup(void **state)
{
	struct sig s = { .fs = 25600, .rpm0 = 100, .rpm1 = 1000, .dur_s = 60, .ppr = 1,
			 .n_lines = 2,
			 .line = { { .carrier_order = 65, .amp_ms2 = 2.0 },
				   { .carrier_order = 12.1875, .amp_ms2 = 0.5, .phase = 1 } } };
	struct gw_config cfg;
	struct gw_analysis_opts o;
	struct gw_analysis *a;
	struct avg_ctx ctx = { 0 };
	size_t n;
	float *x = sig_render(&s, &n);

	(void)state;
	sig_config(&cfg, 1);
	gw_analysis_opts_default(&o, NULL);
	o.on_result = on_result;
	o.user = &ctx;
	struct gw_rig rig = gw_config_rig(&cfg);
	assert_int_equal(gw_analysis_new(&rig, s.fs, &o, &a), 0);
	assert_int_equal(gw_analysis_push(a, x, n, 2), 0);
	gw_analysis_free(a);
	assert_true(ctx.blocks >= 2);
	print_message("%d blocks, %.1f..%.1f rpm\n", ctx.blocks, ctx.rpm_min, ctx.rpm_max);
	assert_true(ctx.rpm_min < 200 && ctx.rpm_max > 600);
	double *amp = malloc(ctx.n_bins * sizeof(double)), po, pa;

	gw_ospec_avg_get(&ctx.avg, amp);
	assert_int_equal(gw_ospec_peak(amp, ctx.n_bins, ctx.bins_per_order, 65, 0.3, &po, &pa), 0);
	print_message("65: order %.5f amp %.5f (%.4f dB)\n", po, pa, 20 * log10(pa / 2));
	assert_float_equal(po, 65, 0.01);
	assert_float_equal(20 * log10(pa / 2.0), 0, 0.1);
	assert_int_equal(
		gw_ospec_peak(amp, ctx.n_bins, ctx.bins_per_order, 12.19, 0.3, &po, &pa), 0);
	print_message("12.19: order %.5f amp %.5f (%.4f dB)\n", po, pa, 20 * log10(pa / 0.5));
	assert_float_equal(po, 12.1875, 0.01);
	assert_float_equal(20 * log10(pa / 0.5), 0, 0.1);
	free(amp);
	free(ctx.power);
	free(x);
}

/* The angle samples do not depend on how the input is cut. */
static void test_block_invariance(void **state)
{
	struct sig s = { .fs = 20000, .rpm0 = 400, .rpm1 = 1200, .dur_s = 8, .ppr = 2,
			 .n_lines = 1, .line = { { .carrier_order = 65, .amp_ms2 = 5 } },
			 .noise_ms2 = 1 };
	size_t n, m0, m1, m2;
	float *x = sig_render(&s, &n);
	float *y0 = track(x, n, s.fs, 2, 256, n, &m0);
	float *y1 = track(x, n, s.fs, 2, 256, 1, &m1);
	float *y2 = track(x, n, s.fs, 2, 256, 1237, &m2);

	(void)state;
	assert_true(m0 > 1000);
	assert_int_equal(m0, m1);
	assert_int_equal(m0, m2);
	assert_memory_equal(y0, y1, m0 * sizeof(float));
	assert_memory_equal(y0, y2, m0 * sizeof(float));
	free(x);
	free(y0);
	free(y1);
	free(y2);
}

/* The shortest history (0.5 s at 8 kHz: the coarse rings at their 1024-sample minimum) still
 * tracks a steady line exactly. */
static void test_short_history(void **state)
{
	struct sig s = { .fs = 8000, .rpm0 = 3000, .rpm1 = 3000, .dur_s = 6, .ppr = 4,
			 .n_lines = 1, .line = { { .carrier_order = 20, .amp_ms2 = 9.80665 * 10 } } };
	size_t n, m;
	float *x = sig_render(&s, &n);
	float *y;
	struct gw_ospec *o;
	double amp[16 * 64 / 2 + 1], po, pa;

	(void)state;
	track_history_s = 0.5;
	y = track(x, n, s.fs, 4, 64, 1000, &m);
	track_history_s = 10;
	assert_true(m > 16 * 64 + 256);
	assert_int_equal(gw_ospec_new(16 * 64, &o), 0);
	gw_ospec_amplitude(o, y + 256, amp);
	assert_int_equal(gw_ospec_peak(amp, 16 * 64 / 2 + 1, 16, 20, 0.5, &po, &pa), 0);
	assert_float_equal(po, 20, 1e-3);
	assert_float_equal(pa, 1, 2e-3);
	gw_ospec_free(o);
	free(x);
	free(y);
}

/* Every tracked channel is interpolated alone: channel q of a tracker of nch, fed channel 0's
 * signal times 2^q (exact in float), gives 2^q times a one-channel tracker's samples to the
 * bit, whatever its neighbours, for nch = 3, 5 and 6 (channels in groups of four and the
 * remainder), through a run-up that visits several levels and kernel lengths. */
static void test_channels_alike(void **state)
{
	struct sig s = { .fs = 20000, .rpm0 = 300, .rpm1 = 1500, .dur_s = 6, .ppr = 2,
			 .n_lines = 1, .line = { { .carrier_order = 65, .amp_ms2 = 5 } },
			 .noise_ms2 = 1 };
	size_t n, m1;
	float *x = sig_render(&s, &n);
	float *y1 = track(x, n, s.fs, 2, 256, 4096, &m1);
	const size_t counts[] = { 3, 5, 6 };

	(void)state;
	assert_true(m1 > 1000);
	for (size_t c_i = 0; c_i < sizeof counts / sizeof counts[0]; c_i++) {
		const size_t nch = counts[c_i], stride = nch + 1;
		float *xs = malloc(n * stride * sizeof(float));
		float *y = malloc(m1 * nch * sizeof(float));
		int map[6];
		struct gw_tacho_opts to;
		struct gw_tacho *t;
		struct gw_cot *c;
		struct gw_cot_opts co = { .rate_hz = s.fs, .n_channels = nch,
					  .samples_per_rev = 256, .max_order = 0.4 * 256,
					  .history_s = track_history_s };
		size_t got = 0;

		for (size_t q = 0; q < nch; q++)
			map[q] = (int)q;
		for (size_t i = 0; i < n; i++) {
			for (size_t q = 0; q < nch; q++)
				xs[i * stride + q] = ldexpf(x[2 * i], (int)q);
			xs[i * stride + nch] = x[2 * i + 1];
		}
		gw_tacho_opts_default(&to);
		to.rate_hz = s.fs;
		to.pulses_per_rev = 2;
		to.ratio = SIG_CARRIER_PER_INPUT;
		assert_int_equal(gw_tacho_new(&to, &t), 0);
		assert_int_equal(gw_cot_new(&co, &c), 0);
		for (size_t i = 0; i < n; i += 1000) {
			size_t k = i + 1000 < n ? 1000 : n - i;

			gw_tacho_push(t, xs + i * stride + nch, k, stride);
			gw_cot_push(c, xs + i * stride, k, stride, map);
			got += gw_cot_run(c, t, y + got * nch, NULL, m1 - got);
		}
		assert_int_equal(got, m1);
		for (size_t k = 0; k < m1; k++)
			for (size_t q = 0; q < nch; q++)
				if (y[k * nch + q] != ldexpf(y1[k], (int)q))
					fail_msg("%zu channels: sample %zu channel %zu: %.9g, not %.9g",
						 nch, k, q, (double)y[k * nch + q],
						 (double)ldexpf(y1[k], (int)q));
		gw_cot_free(c);
		gw_tacho_free(t);
		free(xs);
		free(y);
	}
	free(x);
	free(y1);
}

static void test_bad_options(void **state)
{
	struct gw_cot *c;
	struct gw_cot_opts co = { .rate_hz = 1000, .n_channels = 1, .samples_per_rev = 100,
				  .max_order = 10 };

	(void)state;
	assert_int_equal(gw_cot_new(&co, &c), -EINVAL);
	co.samples_per_rev = 128;
	co.max_order = 64;
	assert_int_equal(gw_cot_new(&co, &c), -EINVAL);
	co.max_order = 50;
	assert_int_equal(gw_cot_new(&co, &c), 0);
	gw_cot_free(c);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_unit_sine),
		cmocka_unit_test(test_runup),
		cmocka_unit_test(test_block_invariance),
		cmocka_unit_test(test_channels_alike),
		cmocka_unit_test(test_short_history),
		cmocka_unit_test(test_bad_options),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
