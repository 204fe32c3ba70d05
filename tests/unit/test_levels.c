/* Levels every interval (dsp/levels.h) on analytic signals: the time statistics of a sine and
 * of Gaussian noise, the velocity band, the rpm from the tacho, interval boundaries in frames
 * whatever the pushes, gaps; and the operating-state classifier on synthetic rpm series. */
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
#include "dsp/levels.h"
#include "signals.h"

#define MAX_RES 64

struct got {
	size_t n;
	struct gw_levels_result r[MAX_RES];
	struct gw_levels_sensor s[MAX_RES];
	double values[MAX_RES][GW_LEVELS_PER_SENSOR];
};

static void collect(const struct gw_levels_result *r, void *user)
{
	struct got *g = user;

	assert_true(g->n < MAX_RES);
	assert_int_equal(r->n_sensors, 1);
	assert_int_equal(r->n_values, GW_LEVELS_PER_SENSOR);
	g->r[g->n] = *r;
	g->s[g->n] = r->sensor[0];
	for (size_t k = 0; k < r->n_values; k++)
		g->values[g->n][k] = r->values[k].value;
	g->n++;
}

static struct gw_levels *make(struct gw_config *cfg, double fs, const struct gw_levels_cfg *lc,
			      struct got *g)
{
	struct gw_levels *l;
	struct gw_levels_cfg d;

	gw_levels_cfg_default(&d);
	if (!lc)
		lc = &d;
	memset(g, 0, sizeof *g);
	struct gw_rig rig = gw_config_rig(cfg);

	assert_int_equal(gw_levels_new(&rig, fs, lc, collect, g, &l), 0);
	return l;
}

/* frames of [a sine of amp m/s^2 at f Hz, the tacho of s] */
static float *sine_frames(double fs, double dur_s, double amp, double f, size_t *n)
{
	struct sig s = { .fs = fs, .rpm0 = 890, .rpm1 = 890, .dur_s = dur_s, .ppr = 1 };
	float *x = sig_render(&s, n);

	assert_non_null(x);
	for (size_t i = 0; i < *n; i++)
		x[2 * i] = sig_volts(amp * sin(2 * M_PI * f * (double)i / fs));
	return x;
}

/* A sine: RMS A / sqrt 2, peak A, crest sqrt 2, kurtosis 1.5; the names; the tacho's rpm. */
static void test_sine(void **state)
{
	struct gw_config cfg;
	struct got g;
	const double fs = 51200, amp = 10, f = 125;
	size_t n;
	float *x = sine_frames(fs, 4, amp, f, &n);

	(void)state;
	sig_config(&cfg, 1);
	struct gw_levels *l = make(&cfg, fs, NULL, &g);

	assert_int_equal(gw_levels_interval_frames(l), 51200);
	assert_int_equal(gw_levels_state(l), GW_OPSTATE_UNKNOWN);
	assert_true(isnan(gw_levels_rpm(l)));
	assert_int_equal(gw_levels_push(l, 0, x, n, 2), 0);
	assert_int_equal(g.n, 4);
	for (size_t k = 0; k < g.n; k++) {
		assert_int_equal(g.r[k].index, k);
		assert_true(g.r[k].t_end_s == (double)(k + 1));
		assert_true(g.r[k].interval_s == 1.0);
		assert_int_equal(g.r[k].frames, 51200);
		assert_float_equal(g.s[k].rms, amp / sqrt(2), amp * 1e-5);
		assert_float_equal(g.s[k].peak, amp, amp * 1e-4);
		assert_float_equal(g.s[k].crest, sqrt(2), 1e-4);
		assert_float_equal(g.s[k].kurtosis, 1.5, 1e-4);
		assert_float_equal(g.values[k][0], g.s[k].rms, 0);
		assert_float_equal(g.values[k][3], g.s[k].kurtosis, 0);
		assert_float_equal(g.values[k][4], g.s[k].velocity_rms_mm_s, 0);
		/* 890 rpm, one pulse per revolution: 14 or 15 periods end in each second */
		assert_float_equal(g.r[k].rpm, 890, 890 * 1e-4);
	}
	/* the dwell of 3 s: the state from the third interval */
	assert_int_equal(g.r[0].state, GW_OPSTATE_UNKNOWN);
	assert_int_equal(g.r[1].state, GW_OPSTATE_UNKNOWN);
	assert_int_equal(g.r[2].state, GW_OPSTATE_STEADY);
	assert_int_equal(gw_levels_state(l), GW_OPSTATE_STEADY);
	assert_float_equal(gw_levels_rpm(l), 890, 0.1);
	gw_levels_free(l);
	free(x);
}

static void names_of(const struct gw_levels_result *r, void *user)
{
	int *ok = user;
	static const char *const names[] = { "ring_a.rms", "ring_a.peak", "ring_a.crest",
					     "ring_a.kurtosis", "ring_a.velocity_rms" };
	static const char *const units[] = { "m/s^2", "m/s^2", "", "", "mm/s" };

	for (size_t k = 0; k < GW_LEVELS_PER_SENSOR; k++) {
		assert_string_equal(r->values[k].name, names[k]);
		assert_string_equal(r->values[k].unit, units[k]);
	}
	assert_string_equal(r->sensor[0].name, "ring_a");
	(*ok)++;
}

static void test_names(void **state)
{
	struct gw_config cfg;
	struct gw_levels_cfg lc;
	struct gw_levels *l;
	int ok = 0;
	size_t n;
	float *x = sine_frames(8000, 1, 1, 100, &n);

	(void)state;
	sig_config(&cfg, 1);
	gw_levels_cfg_default(&lc);
	struct gw_rig rig = gw_config_rig(&cfg);

	assert_int_equal(gw_levels_new(&rig, 8000, &lc, names_of, &ok, &l), 0);
	assert_int_equal(gw_levels_push(l, 0, x, n, 2), 0);
	assert_int_equal(ok, 1);
	/* a push that lacks the tacho's channel */
	assert_int_equal(gw_levels_push(l, n, x, 1, 1), -EINVAL);
	gw_levels_free(l);
	/* an interval under two frames, no callback */
	lc.interval_s = 1e-4;
	assert_int_equal(gw_levels_new(&rig, 8000, &lc, names_of, &ok, &l), -EINVAL);
	gw_levels_cfg_default(&lc);
	assert_int_equal(gw_levels_new(&rig, 8000, &lc, NULL, &ok, &l), -EINVAL);
	free(x);
}

/* Gaussian noise: kurtosis 3, RMS sigma. */
static void test_gaussian(void **state)
{
	struct gw_config cfg;
	struct got g;
	struct sig s = { .fs = 51200, .rpm0 = 890, .rpm1 = 890, .dur_s = 3, .ppr = 1,
			 .noise_ms2 = 5, .seed = 7 };
	size_t n;
	float *x = sig_render(&s, &n);

	(void)state;
	sig_config(&cfg, 1);
	struct gw_levels *l = make(&cfg, s.fs, NULL, &g);

	assert_int_equal(gw_levels_push(l, 0, x, n, 2), 0);
	assert_int_equal(g.n, 3);
	for (size_t k = 0; k < g.n; k++) {
		/* 51200 samples: the estimate's spread is sqrt(24 / n) = 0.02 */
		assert_float_equal(g.s[k].kurtosis, 3, 0.1);
		assert_float_equal(g.s[k].rms, 5, 5 * 0.02);
		assert_true(g.s[k].crest > 3.5 && g.s[k].crest < 6);
	}
	gw_levels_free(l);
	free(x);
}

/* The velocity of a settled interval for a sine of amp m/s^2 at f Hz, mm/s. */
static double velocity_of(double fs, double f, double amp)
{
	struct gw_config cfg;
	struct got g;
	size_t n;
	float *x = sine_frames(fs, 3, amp, f, &n);

	sig_config(&cfg, 1);
	struct gw_levels *l = make(&cfg, fs, NULL, &g);

	assert_int_equal(gw_levels_push(l, 0, x, n, 2), 0);
	assert_int_equal(g.n, 3);
	gw_levels_free(l);
	free(x);
	/* the last one: the filters have settled for two seconds */
	return g.s[2].velocity_rms_mm_s;
}

/* ISO 20816 band: in band a sine of A at f gives A / (2 pi f sqrt 2) m/s; 3 Hz and 3 kHz
 * are strongly attenuated. */
static void test_velocity_band(void **state)
{
	const double fs = 51200, amp = 10;
	const double in_band[] = { 15, 40, 125, 400, 790 };
	/* the band runs decimated: to 6400 Hz (51.2 kHz / 8, 25.6 kHz / 4), to 5512.5 Hz at
	 * 44.1 kHz (the lowest band rate, where the integrator's correction matters most) */
	const double rates[] = { 51200, 44100, 25600 };

	(void)state;
	for (size_t r = 0; r < sizeof rates / sizeof rates[0]; r++)
		for (size_t i = 0; i < sizeof in_band / sizeof in_band[0]; i++) {
			const double f = in_band[i], want = amp / (2 * M_PI * f * sqrt(2)) * 1000;
			const double got = velocity_of(rates[r], f, amp);

			if (fabs(got - want) > 0.02 * want)
				fail_msg("%g Hz at %g Hz: %g mm/s, expected %g", f, rates[r], got,
					 want);
		}
	/* the edges are the Butterworth's -3 dB points */
	const double edge = amp / (2 * M_PI * 10 * sqrt(2)) * 1000;

	assert_float_equal(velocity_of(fs, 10, amp), edge / sqrt(2), edge * 0.03);
	for (double f = 3; f < 4000; f += 2997) {
		const double unfiltered = amp / (2 * M_PI * f * sqrt(2)) * 1000;
		const double got = velocity_of(fs, f, amp);

		if (!(got < 0.001 * unfiltered))
			fail_msg("%g Hz: %g mm/s, not attenuated below 0.1 %% of %g", f, got,
				 unfiltered);
	}
	/* at a sampling rate of 4 kHz the band ends at Nyquist: 125 Hz still right */
	const double want = amp / (2 * M_PI * 125 * sqrt(2)) * 1000;

	assert_float_equal(velocity_of(4000, 125, amp), want, want * 0.02);
}

/* Interval boundaries are stream frames: pushes of odd sizes give the same results to the
 * bit, a stream that starts mid-interval first gives the rest of that interval. */
static void test_boundaries(void **state)
{
	struct gw_config cfg;
	struct gw_levels_cfg lc;
	static struct got one, cut;
	struct sig s = { .fs = 44100, .rpm0 = 600, .rpm1 = 1200, .dur_s = 3.3, .ppr = 2,
			 .noise_ms2 = 3, .seed = 11, .n_lines = 1,
			 .line = { { .carrier_order = 65, .amp_ms2 = 20 } } };
	size_t n;
	float *x = sig_render(&s, &n);
	const size_t sizes[] = { 1, 7, 1021, 4099, 13, 333, 2 };

	(void)state;
	sig_config(&cfg, 2);
	gw_levels_cfg_default(&lc);
	lc.interval_s = 0.3;                 /* 13230 frames */
	struct gw_levels *a = make(&cfg, s.fs, &lc, &one), *b = make(&cfg, s.fs, &lc, &cut);

	assert_int_equal(gw_levels_interval_frames(a), 13230);
	assert_int_equal(gw_levels_push(a, 0, x, n, 2), 0);
	for (size_t at = 0, i = 0; at < n; i++) {
		size_t k = sizes[i % (sizeof sizes / sizeof sizes[0])];

		k = k < n - at ? k : n - at;
		assert_int_equal(gw_levels_push(b, at, x + 2 * at, k, 2), 0);
		at += k;
	}
	assert_int_equal(one.n, n / 13230);
	assert_int_equal(cut.n, one.n);
	for (size_t k = 0; k < one.n; k++) {
		assert_int_equal(one.r[k].index, k);
		assert_true(one.r[k].t_end_s == (double)((k + 1) * 13230) / 44100);
		assert_int_equal(one.r[k].frames, 13230);
		assert_memory_equal(one.values[k], cut.values[k], sizeof one.values[k]);
		assert_true(one.r[k].rpm == cut.r[k].rpm);
		assert_int_equal(one.r[k].state, cut.r[k].state);
		/* the ramp of 600 -> 1200 rpm over 3.3 s (182 rpm/s): the mean between two
		 * pulses an interval apart, the later one within two periods (50 ms at 600 rpm
		 * and 2 pulses per revolution) before the interval's end; the first interval
		 * ends before the tacho has locked and confirmed */
		const double t_end = one.r[k].t_end_s;

		if (k == 0)
			continue;
		assert_true(one.r[k].rpm > sig_rpm(&s, t_end - 0.3 - 0.1) &&
			    one.r[k].rpm < sig_rpm(&s, t_end - 0.3 / 2));
	}
	gw_levels_free(a);
	gw_levels_free(b);

	/* from stream frame 5000: the first interval holds the 8230 frames left of it */
	a = make(&cfg, s.fs, &lc, &one);
	assert_int_equal(gw_levels_push(a, 5000, x, n - 5000, 2), 0);
	assert_int_equal(one.n, n / 13230);
	assert_int_equal(one.r[0].index, 0);
	assert_int_equal(one.r[0].frames, 13230 - 5000);
	assert_int_equal(one.r[1].frames, 13230);
	gw_levels_free(a);
	free(x);
}

/* Sensors are filtered two at a time in the lanes of a vector, the last of an odd count
 * alone (its high-pass and low-pass in the two lanes): three sensors on the same channel
 * give the same levels to the bit, at each sampling rate's number of half-band stages. */
struct three {
	size_t n;
	struct gw_levels_sensor s[MAX_RES][3];
};

static void collect3(const struct gw_levels_result *r, void *user)
{
	struct three *t = user;

	assert_true(t->n < MAX_RES);
	assert_int_equal(r->n_sensors, 3);
	memcpy(t->s[t->n++], r->sensor, sizeof t->s[0]);
}

static void test_sensor_lanes(void **state)
{
	const double rates[] = { 51200, 25600, 8000 };

	(void)state;
	for (size_t r = 0; r < sizeof rates / sizeof rates[0]; r++) {
		struct gw_config cfg;
		struct gw_levels_cfg lc;
		static struct three t;
		struct sig s = { .fs = rates[r], .rpm0 = 890, .rpm1 = 890, .dur_s = 2.5, .ppr = 1,
				 .noise_ms2 = 3, .seed = 5, .n_lines = 1,
				 .line = { { .carrier_order = 65, .amp_ms2 = 20 } } };
		size_t n;
		float *x = sig_render(&s, &n);
		struct gw_levels *l;

		sig_config(&cfg, 1);
		cfg.n_sensors = 3;
		for (int i = 1; i < 3; i++) {
			cfg.sensor[i] = cfg.sensor[0];
			snprintf(cfg.sensor[i].name, sizeof cfg.sensor[i].name, "ring_%c", 'a' + i);
		}
		gw_levels_cfg_default(&lc);
		struct gw_rig rig = gw_config_rig(&cfg);

		memset(&t, 0, sizeof t);
		assert_int_equal(gw_levels_new(&rig, s.fs, &lc, collect3, &t, &l), 0);
		assert_int_equal(gw_levels_push(l, 0, x, n, 2), 0);
		assert_int_equal(t.n, 2);
		for (size_t k = 0; k < t.n; k++) {
			assert_true(t.s[k][0].velocity_rms_mm_s > 0.1);
			for (int i = 1; i < 3; i++) {
				assert_true(t.s[k][i].rms == t.s[k][0].rms);
				assert_true(t.s[k][i].kurtosis == t.s[k][0].kurtosis);
				if (t.s[k][i].velocity_rms_mm_s != t.s[k][0].velocity_rms_mm_s)
					fail_msg("%g Hz, interval %zu: sensor %d velocity %.17g, "
						 "sensor 0 %.17g", rates[r], k, i,
						 t.s[k][i].velocity_rms_mm_s,
						 t.s[k][0].velocity_rms_mm_s);
			}
		}
		gw_levels_free(l);
		free(x);
	}
}

/* A gap: the interval it cuts short says so, intervals inside it give nothing, the filters
 * and the state restart; a stream that counts from 0 again is a new one. */
static void test_gap(void **state)
{
	struct gw_config cfg;
	struct got g;
	const double fs = 8000;
	size_t n;
	float *x = sine_frames(fs, 10, 4, 100, &n);

	(void)state;
	sig_config(&cfg, 1);
	struct gw_levels *l = make(&cfg, fs, NULL, &g);

	/* 0 .. 2.5 s, then from 5.25 s (frames lost), then gw_levels_gap at 8 s, to 10 s */
	assert_int_equal(gw_levels_push(l, 0, x, 20000, 2), 0);
	assert_int_equal(gw_levels_push(l, 42000, x + 2 * 42000, 22000, 2), 0);
	gw_levels_gap(l);
	assert_int_equal(gw_levels_push(l, 64000, x + 2 * 64000, 16000, 2), 0);
	/* intervals 0 and 1 whole, 2 cut at 2.5 s, 5 begun at 5.25 s, 6 to 9 whole */
	assert_int_equal(g.n, 8);
	const uint64_t idx[] = { 0, 1, 2, 5, 6, 7, 8, 9 };
	const uint64_t frames[] = { 8000, 8000, 4000, 6000, 8000, 8000, 8000, 8000 };

	for (size_t k = 0; k < g.n; k++) {
		assert_int_equal(g.r[k].index, idx[k]);
		assert_int_equal(g.r[k].frames, frames[k]);
		assert_true(g.r[k].t_end_s == (double)(idx[k] + 1));
		assert_float_equal(g.s[k].rms, 4 / sqrt(2), 4 * 1e-3);
	}
	/* the state's history restarted with each gap: three intervals again */
	assert_int_equal(g.r[2].state, GW_OPSTATE_STEADY);
	assert_int_equal(g.r[3].state, GW_OPSTATE_UNKNOWN);
	assert_int_equal(g.r[4].state, GW_OPSTATE_UNKNOWN);
	assert_int_equal(g.r[5].state, GW_OPSTATE_STEADY);
	assert_int_equal(g.r[6].state, GW_OPSTATE_UNKNOWN);
	assert_int_equal(g.r[7].state, GW_OPSTATE_UNKNOWN);
	/* back to frame 0: a new stream, the partial interval dropped */
	assert_int_equal(gw_levels_push(l, 0, x, 12000, 2), 0);
	assert_int_equal(g.n, 9);
	assert_int_equal(g.r[8].index, 0);
	assert_int_equal(g.r[8].frames, 8000);
	gw_levels_free(l);
	free(x);
}

/* The tacho on the carrier (rpm converted to the input shaft); no pulse at all (stopped
 * once a period at stopped_rpm has passed); no tacho in the rig (rpm unknown). */
static void test_rpm(void **state)
{
	struct gw_config cfg;
	struct got g;
	struct sig s = { .fs = 8000, .rpm0 = 890, .rpm1 = 890, .dur_s = 4, .ppr = 6,
			 .tacho_on_carrier = 1 };
	size_t n;
	float *x = sig_render(&s, &n);

	(void)state;
	sig_config(&cfg, 6);
	cfg.tacho.shaft = GW_SHAFT_CARRIER;
	struct gw_levels *l = make(&cfg, s.fs, NULL, &g);

	assert_int_equal(gw_levels_push(l, 0, x, n, 2), 0);
	assert_int_equal(g.n, 4);
	for (size_t k = 0; k < g.n; k++)
		assert_float_equal(g.r[k].rpm, 890, 890 * 1e-3);
	gw_levels_free(l);

	for (size_t i = 0; i < n; i++)
		x[2 * i + 1] = 0;
	sig_config(&cfg, 1);
	l = make(&cfg, s.fs, NULL, &g);
	assert_int_equal(gw_levels_push(l, 0, x, n, 2), 0);
	assert_int_equal(g.n, 4);
	assert_true(isnan(g.r[0].rpm));
	/* after 1 s the period at 60 rpm (1 s) is only just over */
	assert_int_equal(g.r[0].state, GW_OPSTATE_UNKNOWN);
	assert_int_equal(g.r[1].state, GW_OPSTATE_STOPPED);
	assert_int_equal(g.r[3].state, GW_OPSTATE_STOPPED);
	assert_true(isnan(g.r[3].rpm));
	gw_levels_free(l);

	cfg.has_tacho = false;
	l = make(&cfg, s.fs, NULL, &g);
	assert_int_equal(gw_levels_push(l, 0, x, n, 2), 0);
	assert_int_equal(g.n, 4);
	assert_true(isnan(g.r[3].rpm));
	assert_int_equal(g.r[3].state, GW_OPSTATE_UNKNOWN);
	gw_levels_free(l);
	free(x);
}

/* A field tacho at a steady 890 rpm, one pulse a revolution: 5 % of the pulses missing and
 * 2 % strays anywhere in the low half of the period (up to 0.04 of a period before the real
 * pulse). The speed comes from the tacho's validation, so every interval still reads 890 rpm
 * within 0.1 % and the state stays steady (counting pulses would read 7 % high with one
 * stray in a second). */
static void test_rpm_field_tacho(void **state)
{
	struct gw_config cfg;
	struct got g;
	struct sig s = { .fs = 8000, .rpm0 = 890, .rpm1 = 890, .dur_s = 20, .ppr = 1 };
	size_t n;
	float *x = sig_render(&s, &n);
	uint64_t rng = 4242;
	long last_missing = -2;
	int n_miss = 0, n_stray = 0;

	(void)state;
	for (long p = 2; p < (long)sig_theta_in(&s, s.dur_s) - 1; p++) {
		const double u = sig_uniform(&rng), at = 0.52 + 0.44 * sig_uniform(&rng);

		for (size_t i = 0; i < n; i++) {
			const double ph = sig_theta_in(&s, (double)i / s.fs);

			if (u < 0.05 && last_missing != p - 1 && ph >= (double)p && ph < p + 0.5)
				x[2 * i + 1] = (float)0.0;
			else if (u >= 0.05 && u < 0.07 && ph >= p + at && ph < p + at + 0.02)
				x[2 * i + 1] = (float)5.0;
		}
		if (u < 0.05 && last_missing != p - 1) {
			last_missing = p;
			n_miss++;
		} else if (u >= 0.05 && u < 0.07) {
			n_stray++;
		}
	}
	assert_true(n_miss > 5 && n_stray > 2);
	sig_config(&cfg, 1);
	struct gw_levels *l = make(&cfg, s.fs, NULL, &g);

	assert_int_equal(gw_levels_push(l, 0, x, n, 2), 0);
	assert_int_equal(g.n, 20);
	for (size_t k = 1; k < g.n; k++) {
		if (!(fabs(g.r[k].rpm - 890) < 0.89))
			fail_msg("interval %zu: %.3f rpm", k, g.r[k].rpm);
		if (k >= 3)
			assert_int_equal(g.r[k].state, GW_OPSTATE_STEADY);
	}
	gw_levels_free(l);
	free(x);
}

/* The classifier on rpm series of 1 s intervals (defaults: stopped < 60 rpm, steady within
 * 2 % over 3 s, ramps from 20 rpm/s). */
static enum gw_opstate feed(struct gw_opstate_tracker *t, double (*rpm)(double), int n)
{
	enum gw_opstate s = GW_OPSTATE_COUNT;

	gw_opstate_reset(t);
	for (int i = 1; i <= n; i++)
		s = gw_opstate_update(t, i, rpm(i), false);
	return s;
}

static double steady(double t) { return 890 + 5 * sin(t); }        /* +/- 0.6 % */
static double runup(double t) { return 200 + 50 * t; }
static double coast(double t) { return 1500 - 40 * t; }
static double slow(double t) { return 800 + 10 * t; }              /* 3.4 % over 3 s */
static double wobble(double t) { return 900 + 150 * ((int)t % 2); }
static double crawl(double t) { return 20 + t; }

static void test_opstate(void **state)
{
	struct gw_levels_cfg c;
	struct gw_opstate_tracker *t;

	(void)state;
	gw_levels_cfg_default(&c);
	assert_int_equal(gw_opstate_new(&c, &t), 0);
	/* nothing decided before three intervals */
	assert_int_equal(feed(t, steady, 1), GW_OPSTATE_UNKNOWN);
	assert_int_equal(feed(t, steady, 2), GW_OPSTATE_UNKNOWN);
	assert_int_equal(feed(t, steady, 3), GW_OPSTATE_STEADY);
	assert_int_equal(feed(t, steady, 30), GW_OPSTATE_STEADY);
	assert_int_equal(feed(t, runup, 10), GW_OPSTATE_RUNUP);
	assert_int_equal(feed(t, coast, 10), GW_OPSTATE_COASTDOWN);
	assert_int_equal(feed(t, slow, 10), GW_OPSTATE_VARYING);
	assert_int_equal(feed(t, wobble, 10), GW_OPSTATE_VARYING);
	/* below stopped_rpm at once, whatever the history */
	assert_int_equal(feed(t, crawl, 1), GW_OPSTATE_STOPPED);
	assert_int_equal(feed(t, crawl, 30), GW_OPSTATE_STOPPED);
	/* an unknown speed empties the history */
	feed(t, steady, 10);
	assert_int_equal(gw_opstate_update(t, 11, NAN, false), GW_OPSTATE_UNKNOWN);
	assert_int_equal(gw_opstate_update(t, 12, 890, false), GW_OPSTATE_UNKNOWN);
	assert_int_equal(gw_opstate_update(t, 13, 890, false), GW_OPSTATE_UNKNOWN);
	assert_int_equal(gw_opstate_update(t, 14, 890, false), GW_OPSTATE_STEADY);
	assert_int_equal(gw_opstate_update(t, 15, NAN, true), GW_OPSTATE_STOPPED);
	gw_opstate_free(t);

	/* the thresholds are the configuration's: 10 rpm/s is a run-up from 5 rpm/s, 3.4 %
	 * steady in a band of 5 % */
	c.ramp_rpm_per_s = 5;
	assert_int_equal(gw_opstate_new(&c, &t), 0);
	assert_int_equal(feed(t, slow, 10), GW_OPSTATE_RUNUP);
	gw_opstate_free(t);
	c.steady_band_pct = 5;
	assert_int_equal(gw_opstate_new(&c, &t), 0);
	assert_int_equal(feed(t, slow, 10), GW_OPSTATE_STEADY);
	gw_opstate_free(t);
	/* a dwell of 6 intervals of 0.5 s */
	gw_levels_cfg_default(&c);
	c.interval_s = 0.5;
	assert_int_equal(gw_opstate_new(&c, &t), 0);
	for (int i = 1; i <= 5; i++)
		assert_int_equal(gw_opstate_update(t, i * 0.5, 890, false), GW_OPSTATE_UNKNOWN);
	assert_int_equal(gw_opstate_update(t, 3.0, 890, false), GW_OPSTATE_STEADY);
	gw_opstate_free(t);

	assert_string_equal(gw_opstate_name(GW_OPSTATE_RUNUP), "runup");
	assert_string_equal(gw_opstate_name(GW_OPSTATE_COASTDOWN), "coastdown");
	assert_string_equal(gw_opstate_name(GW_OPSTATE_COUNT), "?");
}

static void test_cfg_check(void **state)
{
	struct gw_levels_cfg c;
	struct gw_check ck;

	(void)state;
	gw_levels_cfg_default(&c);
	assert_int_equal(gw_levels_cfg_check(&c, &ck), 0);
	c.state_dwell_s = 1.5;
	assert_int_equal(gw_levels_cfg_check(&c, &ck), -EINVAL);
	assert_string_equal(ck.key[0], "state_dwell_s");
	c.interval_s = 0.5;
	assert_int_equal(gw_levels_cfg_check(&c, &ck), 0);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_sine),
		cmocka_unit_test(test_names),
		cmocka_unit_test(test_gaussian),
		cmocka_unit_test(test_velocity_band),
		cmocka_unit_test(test_boundaries),
		cmocka_unit_test(test_gap),
		cmocka_unit_test(test_sensor_lanes),
		cmocka_unit_test(test_rpm),
		cmocka_unit_test(test_rpm_field_tacho),
		cmocka_unit_test(test_opstate),
		cmocka_unit_test(test_cfg_check),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
