/* Tacholess tracking on analytic signals of the rig (signals.h): the planet-pass lines at
 * carrier orders 63 and 66 (the mesh 65 itself absent, as on a ring-mounted sensor), weak
 * neighbours and noise. Seeded once with a speed 1 % off, the tracker must find the right
 * line, then follow steady running and a run-up on its own: speed and angle against the
 * exact ones of the signal. */
#include <errno.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <cmocka.h>

#include "dsp/tacholess.h"
#include "signals.h"

#define CPI SIG_CARRIER_PER_INPUT

static struct gw_tacholess *make(double fs)
{
	struct gw_tacholess_opts o = { .rate_hz = fs, .n_orders = 2,
				       .orders = { 66 * CPI, 63 * CPI }, .ratio = 1,
				       .min_rpm = 60 };
	struct gw_tacholess *t;

	assert_int_equal(gw_tacholess_new(&o, &t), 0);
	return t;
}

static void rig_lines(struct sig *s, double noise_ms2)
{
	/* 63 stronger than 66 here: the tracker must pick it over the first candidate */
	const struct sig_line l[] = { { 63, 3.0, 0.3, 0, 0 }, { 66, 2.0, 1.1, 0, 0 },
				      { 64, 0.3, 2.0, 0, 0 }, { 65, 0.2, 0.7, 0, 0 },
				      { 126, 1.0, 0.2, 0, 0 }, { 3, 0.5, 0.0, 0, 0 } };

	for (size_t i = 0; i < sizeof l / sizeof l[0]; i++)
		s->line[i] = l[i];
	s->n_lines = (int)(sizeof l / sizeof l[0]);
	s->noise_ms2 = noise_ms2;
}

struct run {
	double lock_s;          /* when it first gave an angle */
	double speed_rms_pct, speed_max_pct, angle_max_revs;
	double order;
};

/* Push the signal in 1000-sample pieces, hinted with seed_rpm times the true speed until
 * hint_s (a tacho that then dies); from settle_s on,
 * every 0.05 s: the speed against the signal's at the angle curve's end, the angle against
 * the signal's (their offset taken at the first comparison). */
static void track(const struct sig *s, double seed, double hint_s, double settle_s,
		  struct run *out)
{
	size_t n;
	float *x = sig_render(s, &n);
	struct gw_tacholess *t = make(s->fs);
	struct gw_tacho *a = gw_tacholess_tacho(t);
	double next = settle_s, off = NAN, sum2 = 0, cnt = 0;

	assert_non_null(x);
	*out = (struct run){ .lock_s = NAN };
	for (size_t i = 0; i < n; i += 1000) {
		const size_t k = n - i < 1000 ? n - i : 1000;

		if ((double)i / s->fs < hint_s)
			gw_tacholess_hint(t, seed * sig_rpm(s, (double)i / s->fs));

		gw_tacholess_push(t, x + 2 * i, k, 2);
		const double now = (double)(i + k) / s->fs, until = gw_tacho_known_until(a);

		if (isnan(out->lock_s) && gw_tacholess_locked(t))
			out->lock_s = now;
		if (now < next || !isfinite(until))
			continue;
		next += 0.05;
		double revs, rps;

		assert_int_equal(gw_tacho_angle(a, until, &revs, &rps), 0);
		const double e = 100 * (60 * rps - sig_rpm(s, until)) / sig_rpm(s, until);
		const double th = sig_theta_in(s, until);

		if (isnan(off))
			off = revs - th;
		const double ea = fabs(revs - th - off);

		sum2 += e * e;
		cnt++;
		if (fabs(e) > out->speed_max_pct)
			out->speed_max_pct = fabs(e);
		if (ea > out->angle_max_revs)
			out->angle_max_revs = ea;
		assert_true(gw_tacholess_locked(t));
	}
	assert_true(cnt > 10);
	out->speed_rms_pct = sqrt(sum2 / cnt);
	out->order = gw_tacholess_order(t);
	printf("    lock %.2f s, speed error rms %.4f %% max %.4f %%, angle within %.5f input revs, "
	       "order %.3f, line %.1f dB over its floor\n", out->lock_s, out->speed_rms_pct,
	       out->speed_max_pct, out->angle_max_revs, out->order, gw_tacholess_snr_db(t));
	gw_tacholess_free(t);
	free(x);
}

/* Steady 890 rpm, 0.5 m/s^2 of noise, hinted 1 % high for the first 3 s only: the stronger
 * line (63) is taken, the speed holds within 0.05 % and the angle within 0.005 input
 * revolutions (0.06 of a mesh cycle) over 20 s. */
static void test_steady(void **state)
{
	struct sig s = { .fs = 25600, .rpm0 = 890, .rpm1 = 890, .dur_s = 24, .ppr = 1 };
	struct run r;

	(void)state;
	rig_lines(&s, 0.5);
	track(&s, 1.01, 3, 4, &r);
	assert_true(r.lock_s < 3.5);
	assert_float_equal(r.order, 63 * CPI, 1e-12);
	assert_true(r.speed_max_pct < 0.05);
	assert_true(r.angle_max_revs < 0.005);
}

/* A run-up 300 -> 1000 rpm in 30 s (23 rpm/s), hinted (1 % low) for the first 4 s only: the
 * tracker follows the rest on its own, speed within 0.3 %, and the angle (of 300+
 * revolutions) within 0.02 of an input revolution. */
static void test_runup(void **state)
{
	struct sig s = { .fs = 25600, .rpm0 = 300, .rpm1 = 1000, .dur_s = 30, .ppr = 1 };
	struct run r;

	(void)state;
	rig_lines(&s, 0.5);
	track(&s, 0.99, 4, 5, &r);
	assert_float_equal(r.order, 63 * CPI, 1e-12);
	assert_true(r.speed_max_pct < 0.3);
	assert_true(r.speed_rms_pct < 0.1);
	assert_true(r.angle_max_revs < 0.02);
}

/* No tacho at all: seeded once with a speed 2 % high known within 3 %, the tracker finds
 * the speed at which both lines stand (not the 66 line where 63 is expected) and holds 890
 * rpm within 0.05 % on its own. */
static void test_rough_seed(void **state)
{
	struct sig s = { .fs = 25600, .rpm0 = 890, .rpm1 = 890, .dur_s = 12, .ppr = 1 };
	size_t n;
	float *x;
	struct gw_tacholess *t = make(s.fs);
	double revs, rps;

	(void)state;
	rig_lines(&s, 0.5);
	x = sig_render(&s, &n);
	gw_tacholess_seed(t, 890 * 1.02, 0.03);
	gw_tacholess_push(t, x, n, 2);
	assert_true(gw_tacholess_locked(t));
	assert_float_equal(gw_tacholess_order(t), 63 * CPI, 1e-12);
	assert_int_equal(gw_tacho_angle(gw_tacholess_tacho(t),
					gw_tacho_known_until(gw_tacholess_tacho(t)), &revs, &rps), 0);
	assert_true(fabs(60 * rps / 890 - 1) < 5e-4);
	assert_true(fabs(gw_tacholess_rpm(t) / 890 - 1) < 5e-4);
	gw_tacholess_free(t);
	free(x);
}

/* Noise alone: a seed finds no line and the tracker never claims a lock. */
static void test_noise_no_lock(void **state)
{
	struct sig s = { .fs = 25600, .rpm0 = 890, .rpm1 = 890, .dur_s = 8, .ppr = 1 };
	size_t n;
	float *x;
	struct gw_tacholess *t = make(s.fs);

	(void)state;
	s.noise_ms2 = 2;
	x = sig_render(&s, &n);
	gw_tacholess_hint(t, 890);
	gw_tacholess_push(t, x, n, 2);
	assert_false(gw_tacholess_locked(t));
	assert_true(isnan(gw_tacholess_rpm(t)));
	assert_false(isfinite(gw_tacho_known_until(gw_tacholess_tacho(t))));
	gw_tacholess_free(t);
	free(x);
}

/* The lines stop (the machine's vibration gone: noise only) while locked: lost within
 * 3 s (the ridge frame is 1.28 s, then half a second below 8 dB), no angle claimed after. */
static void test_line_lost(void **state)
{
	struct sig s = { .fs = 25600, .rpm0 = 890, .rpm1 = 890, .dur_s = 8, .ppr = 1 };
	size_t n;
	float *x;
	struct gw_tacholess *t = make(s.fs);

	(void)state;
	rig_lines(&s, 0.3);
	x = sig_render(&s, &n);
	gw_tacholess_hint(t, 890);
	gw_tacholess_push(t, x, n, 2);
	assert_true(gw_tacholess_locked(t));
	free(x);
	s.n_lines = 0;
	s.noise_ms2 = 0.3;
	x = sig_render(&s, &n);
	gw_tacholess_push(t, x, (size_t)(3 * s.fs), 2);
	assert_false(gw_tacholess_locked(t));
	gw_tacholess_free(t);
	free(x);
}

static void test_bad_args(void **state)
{
	struct gw_tacholess_opts o = { .rate_hz = 1000, .n_orders = 1, .orders = { 13 },
				       .ratio = 1, .min_rpm = 60 };
	struct gw_tacholess *t;

	(void)state;
	assert_int_equal(gw_tacholess_new(&o, &t), -EINVAL);
	o.rate_hz = 51200;
	o.n_orders = 0;
	assert_int_equal(gw_tacholess_new(&o, &t), -EINVAL);
	o.n_orders = 1;
	o.orders[0] = -1;
	assert_int_equal(gw_tacholess_new(&o, &t), -EINVAL);
	o.orders[0] = 13;
	assert_int_equal(gw_tacholess_new(&o, &t), 0);
	gw_tacholess_free(t);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_steady),
		cmocka_unit_test(test_runup),
		cmocka_unit_test(test_rough_seed),
		cmocka_unit_test(test_noise_no_lock),
		cmocka_unit_test(test_line_lost),
		cmocka_unit_test(test_bad_args),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
