/* Tacho: sub-sample pulse times, missing/extra pulse rejection, external inputs. */
#include <errno.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <cmocka.h>

#include "conf/config.h"
#include "dsp/tacho.h"
#include "signals.h"

static struct gw_tacho *make(double fs, int ppr, double ratio)
{
	struct gw_tacho_opts o;
	struct gw_tacho *t;

	gw_tacho_opts_default(&o);
	o.rate_hz = fs;
	o.pulses_per_rev = ppr;
	o.ratio = ratio;
	assert_int_equal(gw_tacho_new(&o, &t), 0);
	return t;
}

/* Steady 890 rpm, one pulse per rev, edges of finite slope: the interpolated crossings make
 * the angle exact to well below a sample, and the ratio scales it to the carrier. */
static void test_steady_subsample(void **state)
{
	const double fs = 51200, ratio = SIG_CARRIER_PER_INPUT;
	struct sig s = { .fs = fs, .rpm0 = 890, .rpm1 = 890, .dur_s = 5, .ppr = 1 };
	size_t n;
	float *x = sig_render(&s, &n);
	struct gw_tacho *t = make(fs, 1, ratio);
	struct gw_tacho_stats st;

	(void)state;
	gw_tacho_push(t, x + 1, n, 2);
	gw_tacho_stats(t, &st);
	assert_true(st.pulses >= 72 && st.pulses <= 74);
	assert_int_equal(st.missing, 0);
	assert_int_equal(st.extra, 0);
	double t1 = 1.0, t2 = 4.0, th1, th2, rps;

	assert_int_equal(gw_tacho_angle(t, t1, &th1, &rps), 0);
	assert_float_equal(rps * 60 / ratio, 890, 890 * 1e-5);
	assert_int_equal(gw_tacho_angle(t, t2, &th2, &rps), 0);
	/* 3 s at 890 rpm on the input, in carrier revolutions */
	assert_float_equal(th2 - th1, 3 * 890 / 60.0 * ratio, 1e-5);
	/* the inverse */
	double tb;

	assert_int_equal(gw_tacho_time_at(t, th1 + 0.123, &tb, NULL), 0);
	assert_float_equal(tb, t1 + 0.123 / (890 / 60.0 * ratio), 1e-6);
	assert_int_equal(gw_tacho_angle(t, 10.0, &th1, &rps), -EAGAIN);
	gw_tacho_free(t);
	free(x);
}

/* Pulse train of 8 pulses/rev over a run-up 200 -> 1000 rpm with 5 % of the pulses missing
 * and 2 % extra pulses anywhere in the low half of the period (0.52 to 0.94: the last ones
 * are within the tolerance, 0.2, of the real pulse's time, and only the pulse after them
 * tells which was real): every one counted, no relock, rpm within 0.1 %. */
static void test_missing_extra(void **state)
{
	const double fs = 25600, dur = 20;
	const int ppr = 8;
	struct sig s = { .fs = fs, .rpm0 = 200, .rpm1 = 1000, .dur_s = dur, .ppr = ppr };
	const size_t frames = (size_t)(dur * fs);
	const size_t n_pulses = (size_t)(sig_theta_in(&s, dur) * ppr) + 2;
	unsigned char *miss = calloc(n_pulses, 1);
	double *extra_at = calloc(n_pulses, sizeof(double));
	float *x = malloc(frames * sizeof(float));
	uint64_t rng = 12345;
	size_t n_miss = 0, n_extra = 0;

	(void)state;
	for (size_t p = 3; p < n_pulses; p++) {
		double u = sig_uniform(&rng);

		if (u < 0.05 && !miss[p - 1]) {
			miss[p] = 1;
			n_miss++;
		} else if (u < 0.07) {
			extra_at[p] = 0.52 + 0.42 * sig_uniform(&rng);
			n_extra++;
		}
	}
	for (size_t i = 0; i < frames; i++) {
		double ph = sig_theta_in(&s, (double)i / fs) * ppr;
		size_t p = (size_t)ph;
		double f = ph - (double)p, v = sig_tacho_v(ph / ppr, ppr);

		if (miss[p] && f < 0.5)
			v = 0;
		if (extra_at[p] > 0 && f >= extra_at[p] && f < extra_at[p] + 0.04)
			v = 5;
		x[i] = (float)v;
	}
	struct gw_tacho *t = make(fs, ppr, 1.0);
	struct gw_tacho_stats st;

	gw_tacho_push(t, x, frames, 1);
	gw_tacho_stats(t, &st);
	print_message("pulses %llu missing %llu (true %zu) extra %llu (true %zu)\n",
		      (unsigned long long)st.pulses, (unsigned long long)st.missing, n_miss,
		      (unsigned long long)st.extra, n_extra);
	assert_true(llabs((long long)st.missing - (long long)n_miss) <= 2);
	assert_true(llabs((long long)st.extra - (long long)n_extra) <= 2);
	assert_int_equal(st.resets, 0);
	for (int i = 0; i < 200; i++) {
		double tq = 1 + 18 * sig_uniform(&rng), th, rps;

		assert_int_equal(gw_tacho_angle(t, tq, &th, &rps), 0);
		double rpm = rps * 60, truth = sig_rpm(&s, tq);

		if (fabs(rpm - truth) > 0.001 * truth)
			fail_msg("t %.3f: rpm %.3f, expected %.3f", tq, rpm, truth);
	}
	gw_tacho_free(t);
	free(x);
	free(miss);
	free(extra_at);
}

/* External pulses (one a revolution, 300 -> 1000 rpm in 30 s, as a run-up of the rig) with
 * 5 % missing and 2 % strays anywhere in the period, pushed one by one: the speed within
 * 0.1 % everywhere, the counts exact, tracking never lost. */
static void test_stray_anywhere(void **state)
{
	struct sig s = { .fs = 51200, .rpm0 = 300, .rpm1 = 1000, .dur_s = 30, .ppr = 1 };
	struct gw_tacho *t = make(51200, 1, 1.0);
	struct gw_tacho_stats st;
	uint64_t rng = 777;
	size_t n_miss = 0, n_extra = 0, n_real = 0;
	double tp = 0, last_missing = -1;
	const int last = (int)sig_theta_in(&s, s.dur_s) - 4; /* the tail waits for confirmation */

	(void)state;
	/* pulse p at the time theta = p; bisection on the monotone sig_theta_in */
	for (int p = 0;; p++) {
		double lo = tp, hi = s.dur_s;

		if (sig_theta_in(&s, hi) < p)
			break;
		for (int i = 0; i < 60; i++) {
			double mid = 0.5 * (lo + hi);

			if (sig_theta_in(&s, mid) < p)
				lo = mid;
			else
				hi = mid;
		}
		double prev = tp, u = sig_uniform(&rng);

		tp = hi;
		if (p > 8 && p < last && u < 0.05 && last_missing != prev) {
			n_miss++;
			last_missing = tp;
			continue;
		}
		if (p > 8 && p < last && u < 0.07) {
			double stray = prev + (0.03 + 0.94 * sig_uniform(&rng)) * (tp - prev);

			gw_tacho_push_pulses(t, &stray, 1);
			n_extra++;
		}
		gw_tacho_push_pulses(t, &tp, 1);
		n_real++;
	}
	gw_tacho_stats(t, &st);
	print_message("pulses %llu (real %zu) missing %llu (true %zu) extra %llu (true %zu)\n",
		      (unsigned long long)st.pulses, n_real, (unsigned long long)st.missing,
		      n_miss, (unsigned long long)st.extra, n_extra);
	assert_int_equal(st.resets, 0);
	assert_int_equal(st.missing, n_miss);
	assert_int_equal(st.extra, n_extra);
	for (int i = 0; i < 400; i++) {
		double tq = 1 + 27 * sig_uniform(&rng), th, rps;

		assert_int_equal(gw_tacho_angle(t, tq, &th, &rps), 0);
		double rpm = rps * 60, truth = sig_rpm(&s, tq);

		if (fabs(rpm - truth) > 0.001 * truth)
			fail_msg("t %.3f: rpm %.3f, expected %.3f", tq, rpm, truth);
	}
	gw_tacho_free(t);
}

/* Steady 600 rpm, one pulse every 0.1 s exactly, with the patterns a field tacho gave (make
 * eval, 5 % missing and 2 % stray pulses placed independently): a stray 5 % of a period
 * before a missing pulse (its interval, 0.95, and the next, 1.05, are both within the
 * tolerance, 0.2, of one period), a stray 1.88 periods after a pulse with the two real ones
 * after it missing (taken, it made the period estimate 0.94 and rejected every true pulse
 * after it: relock), a stray 0.23 % of a period before a missing pulse, and one a sixth of a
 * period before a missing pulse (read as a deceleration of 17 % a pulse, it puts the next
 * true pulse exactly two periods after it; the long stream of make eval lost tracking on
 * it). Each stray is rejected, each missing pulse filled where it was: the angle is 10 t
 * exactly. */
static void test_stray_next_to_missing(void **state)
{
	struct gw_tacho *t = make(1, 1, 1.0);
	struct gw_tacho_stats st;
	const double strays[] = { 1.995, 3.9 + 0.188, 5.99977, 8 - 0.1 / 6 };
	size_t si = 0;

	(void)state;
	for (int n = 0; n < 100; n++) {
		const double tp = 0.1 * n;

		while (si < 4 && strays[si] < tp)
			gw_tacho_push_pulses(t, &strays[si++], 1);
		if (n == 20 || n == 40 || n == 41 || n == 60 || n == 80)
			continue;
		gw_tacho_push_pulses(t, &tp, 1);
	}
	gw_tacho_stats(t, &st);
	assert_int_equal(st.pulses, 99);
	assert_int_equal(st.resets, 0);
	assert_int_equal(st.missing, 5);
	assert_int_equal(st.extra, 4);
	assert_int_equal(st.accepted, 94); /* pulse 99 waits for its confirmation */
	/* the filled pulses where the real ones were */
	const double filled[] = { 20, 40, 41, 60, 80 };

	for (int i = 0; i < 5; i++) {
		double ts;

		assert_int_equal(gw_tacho_time_at(t, filled[i], &ts, NULL), 0);
		assert_float_equal(ts, filled[i] / 10, 1e-9);
	}
	for (double tq = 0.3; tq < 9.7; tq += 0.0137) {
		double th, rps;

		assert_int_equal(gw_tacho_angle(t, tq, &th, &rps), 0);
		if (fabs(th - 10 * tq) > 1e-9 || fabs(rps - 10) > 1e-7)
			fail_msg("t %.4f: theta %.9f rev/s %.9f, expected %.9f and 10", tq, th, rps,
				 10 * tq);
	}
	gw_tacho_free(t);
}

/* Reference revolutions at t of a rig that runs 300 rpm for 20 s, then runs up at 700 rpm in
 * 30 s to 1000 rpm, then runs on at 1000 rpm (the long stream's sharp corners of speed); and
 * the time of revolution p. */
static double corner_theta(double t)
{
	const double w0 = 5, a = 700.0 / 30 / 60;

	if (t < 20)
		return w0 * t;
	if (t < 50)
		return 100 + w0 * (t - 20) + a * (t - 20) * (t - 20) / 2;
	return 100 + w0 * 30 + a * 450 + (w0 + a * 30) * (t - 50);
}

static double corner_time(double p)
{
	const double w0 = 5, a = 700.0 / 30 / 60, th50 = 100 + w0 * 30 + a * 450;

	if (p < 100)
		return p / w0;
	if (p < th50)
		return 20 + (-w0 + sqrt(w0 * w0 + 2 * a * (p - 100))) / a;
	return 50 + (p - th50) / (w0 + a * 30);
}

/* The period changes by 1.6 % from one pulse to the next when the run-up starts at 300 rpm
 * (one pulse a revolution): the pulse at the corner is where the prediction put it but the
 * one after it is not, by 0.75 % of a period, more than the confirmation tolerance of a
 * steady train (0.3 %, what a stray beside a missing pulse is told apart by); the pulses
 * after the corner are taken once two of them confirm the new speed. On a clean train
 * nothing is rejected or filled and the knots are the pulses. With 5 % missing and 2 % stray
 * pulses placed independently (a stray beside a missing pulse too) the angle and the speed
 * are the clean train's within 0.1 % away from the corner. */
static void test_acceleration_corner(void **state)
{
	struct gw_tacho *clean = make(1, 1, 1.0), *t = make(1, 1, 1.0);
	struct gw_tacho_stats st;
	uint64_t rng = 4242;
	size_t n_miss = 0, n_extra = 0, run = 0;
	const int last = (int)corner_theta(54) - 3;

	(void)state;
	for (int p = 0; p <= last; p++) {
		const double tp = corner_time(p), prev = corner_time(p - 1);

		gw_tacho_push_pulses(clean, &tp, 1);
		if (p > 8 && p < last - 4 && sig_uniform(&rng) < 0.02) {
			const double stray = prev + (0.03 + 0.94 * sig_uniform(&rng)) * (tp - prev);

			gw_tacho_push_pulses(t, &stray, 1);
			n_extra++;
		}
		if (p > 8 && p < last - 4 && run < 2 && sig_uniform(&rng) < 0.05) {
			n_miss++;
			run++;
			continue;
		}
		run = 0;
		gw_tacho_push_pulses(t, &tp, 1);
	}
	gw_tacho_stats(clean, &st);
	assert_int_equal(st.resets, 0);
	assert_int_equal(st.missing, 0);
	assert_int_equal(st.extra, 0);
	for (int p = 1; p < last - 3; p++) {
		double ts;

		assert_int_equal(gw_tacho_time_at(clean, p, &ts, NULL), 0);
		assert_float_equal(ts, corner_time(p), 1e-9);
	}
	gw_tacho_stats(t, &st);
	print_message("pulses %llu missing %llu (true %zu) extra %llu (true %zu)\n",
		      (unsigned long long)st.pulses, (unsigned long long)st.missing, n_miss,
		      (unsigned long long)st.extra, n_extra);
	assert_int_equal(st.resets, 0);
	assert_int_equal(st.missing, n_miss);
	assert_int_equal(st.extra, n_extra);
	for (double tq = 1; tq < 53; tq += 0.0113) {
		double th, rps, th0, rps0;

		assert_int_equal(gw_tacho_angle(clean, tq, &th0, &rps0), 0);
		assert_int_equal(gw_tacho_angle(t, tq, &th, &rps), 0);
		/* within a period or two of the corner, the curve through clean pulses is itself
		 * 0.4 % off the true speed (it is smooth, the speed has a kink) */
		if (tq > 19.8 && tq < 20.6)
			continue;
		if (fabs(rps - rps0) > 1e-3 * rps0 || fabs(th - th0) > 1e-3)
			fail_msg("t %.4f: %.6f rev, %.6f rev/s; clean tacho %.6f, %.6f", tq, th, rps, th0,
				 rps0);
	}
	gw_tacho_free(clean);
	gw_tacho_free(t);
}

/* External pulse times with 5 % missing, and an encoder angle stream. */
static void test_external(void **state)
{
	struct sig s = { .fs = 1, .rpm0 = 600, .rpm1 = 1200, .dur_s = 10, .ppr = 4 };
	struct gw_tacho *t = make(1, 4, 2.0);
	uint64_t rng = 99;
	struct gw_tacho_stats st;
	size_t dropped = 0;

	(void)state;
	/* pulse p at theta = p / 4: solve the quadratic of sig_theta_in */
	double acc = (s.rpm1 - s.rpm0) / s.dur_s / 60, v0 = s.rpm0 / 60;

	for (int p = 1; p < 600; p++) {
		double th = p / 4.0, tp = (-v0 + sqrt(v0 * v0 + 2 * acc * th)) / acc;

		if (p > 5 && sig_uniform(&rng) < 0.05) {
			dropped++;
			continue;
		}
		gw_tacho_push_pulses(t, &tp, 1);
	}
	gw_tacho_stats(t, &st);
	assert_true(llabs((long long)st.missing - (long long)dropped) <= 1);
	for (double tq = 0.5; tq < 9; tq += 0.37) {
		double th, rps;

		assert_int_equal(gw_tacho_angle(t, tq, &th, &rps), 0);
		assert_float_equal(rps * 60 / 2.0, sig_rpm(&s, tq), 0.005 * sig_rpm(&s, tq));
	}
	gw_tacho_free(t);

	t = make(1, 1, 1.0);
	for (int i = 0; i <= 10000; i++) {
		double ts = i / 1000.0;

		gw_tacho_push_angle(t, ts, sig_theta_in(&s, ts));
	}
	double th0, th1, rps;

	assert_int_equal(gw_tacho_angle(t, 2.0005, &th0, NULL), 0);
	assert_int_equal(gw_tacho_angle(t, 7.2503, &th1, &rps), 0);
	assert_float_equal(th1 - th0, sig_theta_in(&s, 7.2503) - sig_theta_in(&s, 2.0005), 1e-6);
	assert_float_equal(rps * 60, sig_rpm(&s, 7.2503), 1e-3);
	/* going backwards is refused and counted */
	gw_tacho_push_angle(t, 10.5, 0);
	gw_tacho_stats(t, &st);
	assert_int_equal(st.extra, 1);
	gw_tacho_free(t);
}

/* The same samples in blocks of 1, 7 and all at once give identical pulses and angles. */
static void test_block_invariance(void **state)
{
	struct sig s = { .fs = 10000, .rpm0 = 300, .rpm1 = 900, .dur_s = 4, .ppr = 3 };
	size_t n;
	float *x = sig_render(&s, &n);
	const size_t sizes[] = { 1, 7, 1000000 };
	double ref[50];

	(void)state;
	for (size_t k = 0; k < 3; k++) {
		struct gw_tacho *t = make(s.fs, 3, 1);

		for (size_t i = 0; i < n; i += sizes[k])
			gw_tacho_push(t, x + 2 * i + 1, i + sizes[k] < n ? sizes[k] : n - i, 2);
		for (int q = 0; q < 50; q++) {
			double th;

			assert_int_equal(gw_tacho_angle(t, 0.5 + q * 0.06, &th, NULL), 0);
			if (k == 0)
				ref[q] = th;
			else
				assert_true(th == ref[q]);
		}
		gw_tacho_free(t);
	}
	free(x);
}

static void test_bad_options(void **state)
{
	struct gw_tacho_opts o;
	struct gw_tacho *t;

	(void)state;
	gw_tacho_opts_default(&o);
	o.pulses_per_rev = 0;
	assert_int_equal(gw_tacho_new(&o, &t), -EINVAL);
	gw_tacho_opts_default(&o);
	o.ratio = -1;
	assert_int_equal(gw_tacho_new(&o, &t), -EINVAL);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_steady_subsample),
		cmocka_unit_test(test_missing_extra),
		cmocka_unit_test(test_stray_anywhere),
		cmocka_unit_test(test_stray_next_to_missing),
		cmocka_unit_test(test_acceleration_corner),
		cmocka_unit_test(test_external),
		cmocka_unit_test(test_block_invariance),
		cmocka_unit_test(test_bad_options),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
