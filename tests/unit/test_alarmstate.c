/* Alarm state: per-component CUSUM, its threshold from the design false-alarm rate, the
 * weights of overlapping, long and short blocks, danger, hysteresis, acknowledge; and the
 * false-alarm rate and detection delay measured on seeded normal deviations. */
#include <errno.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "diag/alarmstate.h"

/* the shipped [diagnosis]: 1e-4 false alarms per hour over 3 components, 16 s units,
 * alert_z 6 (reference value 3), danger_z 40, hysteresis 2 */
static const struct gw_alarmstate_opts shipped = { 1e-4, 16, 6, 40, 2, 3 };
/* ARL0 = 3 * 3600 / (1e-4 * 16) = 675000 units. Siegmund: (exp(6 b) - 6 b - 1) / 18 =
 * ARL0, b = h + 1.166, gives h = 1.93657; the one-block bound P(z > h + 3) = 1 / ARL0 gives
 * h = 5.12579 - 3, the larger (by hand: bisection in a calculator) */
#define SHIPPED_SIEGMUND_H 1.9365708
#define SHIPPED_H 2.1257877

static struct gw_alarmstate *make(const struct gw_alarmstate_opts *o)
{
	struct gw_alarmstate *s = NULL;

	assert_int_equal(gw_alarmstate_new(o, &s), 0);
	return s;
}

/* One block [t0, t1] with z for component 0 and 0 for the others. */
static bool block(struct gw_alarmstate *s, double t0, double t1, double z0)
{
	const double z[3] = { z0, isnan(z0) ? NAN : 0, isnan(z0) ? NAN : 0 };

	return gw_alarmstate_update(s, &(struct gw_alarmstate_block){ t0, t1, z, NULL });
}

static void test_bad_options(void **state)
{
	struct gw_alarmstate *s = NULL;
	const struct gw_alarmstate_opts bad[] = {
		{ 0, 16, 6, 40, 2, 3 }, { 1e-4, 0, 6, 40, 2, 3 }, { 1e-4, 16, 0, 40, 2, 3 },
		{ 1e-4, 16, 6, 5, 2, 3 }, { 1e-4, 16, 6, 40, -1, 3 }, { 1e-4, 16, 6, 40, 2, 0 },
		{ 1e-4, 16, 6, 40, 2, GW_ALARMSTATE_MAX_COMPONENTS + 1 }, { NAN, 16, 6, 40, 2, 3 },
		{ INFINITY, 16, 6, 40, 2, 3 },
	};

	(void)state;
	for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++)
		assert_int_equal(gw_alarmstate_new(&bad[i], &s), -EINVAL);
}

/* The threshold is Siegmund's for the design rate, and ARL grows with h. */
static void test_threshold(void **state)
{
	struct gw_alarmstate *s = make(&shipped);
	const double h = gw_alarmstate_threshold(s);

	(void)state;
	assert_float_equal(h, SHIPPED_H, 1e-6);
	assert_float_equal(gw_alarmstate_arl(SHIPPED_SIEGMUND_H, 3, 0), 3 * 3600 / (1e-4 * 16), 1);
	assert_float_equal(0.5 * erfc((h + 3) / M_SQRT2) * 3 * 3600 / (1e-4 * 16), 1, 1e-5);
	/* Delta = mu - k = 0 (a shift of 3): ARL = b^2 */
	assert_float_equal(gw_alarmstate_arl(h, 3, 3), (h + 1.166) * (h + 1.166), 1e-9);
	assert_true(gw_alarmstate_arl(h + 0.1, 3, 0) > gw_alarmstate_arl(h, 3, 0));
	/* ten times the rate: a lower threshold */
	struct gw_alarmstate_opts o = shipped;

	o.false_alarms_per_h = 1e-3;
	struct gw_alarmstate *t = make(&o);

	assert_true(gw_alarmstate_threshold(t) < h);
	gw_alarmstate_free(t);
	gw_alarmstate_free(s);
}

/* Unit blocks, by hand: S = min(h + 6, max(0, S + z - 3)). */
static void test_hand_sequence(void **state)
{
	struct gw_alarmstate *s = make(&shipped);
	const double h = SHIPPED_H;
	const double z[] = { 4, 4.5, 0, 5.5, 9, 1, 1, 1.5, 0, 0 };
	const double S[] = { 1, 2.5, 0, 2.5, h + 6, h + 4, h + 2, h + 0.5, 0, 0 };
	const int e[] = { 0, 1, 0, 1, 1, 1, 1, 1, 0, 0 };

	(void)state;
	for (size_t i = 0; i < sizeof z / sizeof z[0]; i++) {
		block(s, 16.0 * (double)i, 16.0 * (double)(i + 1), z[i]);
		if (fabs(gw_alarmstate_alert_stat(s, 0) - S[i]) > 1e-6 ||
		    (int)gw_alarmstate_state(s) != e[i])
			fail_msg("block %zu (z %g): S %g state %s, expected %g %s", i, z[i],
				 gw_alarmstate_alert_stat(s, 0), gw_level_name(gw_alarmstate_state(s)),
				 S[i], gw_level_name((enum gw_level)e[i]));
		assert_float_equal(gw_alarmstate_alert_stat(s, 1), 0, 0);
		assert_float_equal(gw_alarmstate_danger_stat(s, 0), 0, 0);
	}
	gw_alarmstate_free(s);
}

/* The weights: an overlapping block brings its hop, a long one sqrt(l) in z and l in k, a
 * short one sqrt(l) in both; a new stream (time going back) counts whole. */
static void test_weights(void **state)
{
	struct gw_alarmstate *s = make(&shipped);

	(void)state;
	/* 16 s blocks every 8 s: after the first, f = 1/2: S = 4, then + (7 - 3) / 2 */
	block(s, 0, 16, 7);
	assert_float_equal(gw_alarmstate_alert_stat(s, 0), 4, 1e-12);
	block(s, 8, 24, 4);
	assert_float_equal(gw_alarmstate_alert_stat(s, 0), 4.5, 1e-12);
	block(s, 16, 32, 1);
	assert_float_equal(gw_alarmstate_alert_stat(s, 0), 3.5, 1e-12);
	gw_alarmstate_free(s);

	/* a 64 s block is 4 units: 2 z - 4 k */
	s = make(&shipped);
	block(s, 0, 64, 8);
	assert_float_equal(gw_alarmstate_alert_stat(s, 0), 4, 1e-12);
	block(s, 64, 128, 5);
	assert_float_equal(gw_alarmstate_alert_stat(s, 0), 2, 1e-12);
	/* a 4 s block is a quarter unit: sqrt(1/4) (z - k) */
	block(s, 128, 132, 11);
	assert_float_equal(gw_alarmstate_alert_stat(s, 0), 6, 1e-12);
	/* overlapping by half: f sqrt(l) (z - k) = 1/2 * 1/2 * 4 */
	block(s, 130, 134, 7);
	assert_float_equal(gw_alarmstate_alert_stat(s, 0), 7, 1e-12);
	/* the stream starts again at 0 (a reload, a new file): all of the block is new */
	block(s, 0, 16, 3.5);
	assert_float_equal(gw_alarmstate_alert_stat(s, 0), 7.5, 1e-12);
	gw_alarmstate_free(s);
}

/* A block not diagnosed (NAN) changes nothing, not even the end of the data counted. */
static void test_nan_ignored(void **state)
{
	struct gw_alarmstate *s = make(&shipped);
	const double z[3] = { 5, NAN, 4 };

	(void)state;
	block(s, 0, 16, 5.5);
	assert_false(block(s, 8, 24, NAN));
	assert_float_equal(gw_alarmstate_alert_stat(s, 0), 2.5, 1e-12);
	assert_int_equal(gw_alarmstate_state(s), GW_LEVEL_ALERT);
	/* a zero-length block neither */
	assert_false(block(s, 20, 20, 9));
	/* half of [8, 24] is new after [0, 16]: the NAN block did not move the end */
	block(s, 8, 24, 5);
	assert_float_equal(gw_alarmstate_alert_stat(s, 0), 3.5, 1e-12);
	/* one component not diagnosed keeps its statistic, the others go on */
	gw_alarmstate_update(s, &(struct gw_alarmstate_block){ 24, 40, z, NULL });
	assert_float_equal(gw_alarmstate_alert_stat(s, 0), 5.5, 1e-12);
	assert_float_equal(gw_alarmstate_alert_stat(s, 1), 0, 0);
	assert_float_equal(gw_alarmstate_alert_stat(s, 2), 1, 1e-12);
	gw_alarmstate_free(s);
}

/* Danger: its statistic takes z - (danger_z - alert_z); or the alert with a severe block. */
static void test_danger(void **state)
{
	struct gw_alarmstate *s = make(&shipped);
	const double z[3] = { 0, 6, 0 };
	const bool severe[3] = { false, true, false };

	(void)state;
	block(s, 0, 16, 38);
	assert_float_equal(gw_alarmstate_danger_stat(s, 0), 1, 1e-12);
	assert_int_equal(gw_alarmstate_state(s), GW_LEVEL_ALERT);
	block(s, 16, 32, 40);
	assert_float_equal(gw_alarmstate_danger_stat(s, 0), 4, 1e-12);
	assert_int_equal(gw_alarmstate_state(s), GW_LEVEL_DANGER);
	assert_int_equal(gw_alarmstate_level(s, 0), GW_LEVEL_DANGER);
	/* healthy again: danger falls at once (D - 37), alert holds on its capped statistic */
	block(s, 32, 48, 0);
	assert_int_equal(gw_alarmstate_state(s), GW_LEVEL_ALERT);
	gw_alarmstate_free(s);

	/* severe (the fitted severity reached danger_severity): danger once alert */
	s = make(&shipped);
	gw_alarmstate_update(s, &(struct gw_alarmstate_block){ 0, 4, z, severe });
	assert_int_equal(gw_alarmstate_state(s), GW_LEVEL_OK); /* (6 - 3) / 2 < h */
	gw_alarmstate_update(s, &(struct gw_alarmstate_block){ 4, 8, z, severe });
	assert_int_equal(gw_alarmstate_state(s), GW_LEVEL_DANGER);
	assert_int_equal(gw_alarmstate_level(s, 1), GW_LEVEL_DANGER);
	assert_int_equal(gw_alarmstate_level(s, 0), GW_LEVEL_OK);
	assert_float_equal(gw_alarmstate_danger_stat(s, 1), SHIPPED_H, 1e-6);
	gw_alarmstate_free(s);
}

/* Hysteresis 1: a held alert stays down to h - 1, a new one needs h. */
static void test_hysteresis(void **state)
{
	struct gw_alarmstate_opts o = shipped;

	o.hysteresis = 1;
	struct gw_alarmstate *s = make(&o);
	const double h = SHIPPED_H;

	(void)state;
	block(s, 0, 16, 3.01 + h); /* S = h + 0.01 */
	assert_int_equal(gw_alarmstate_state(s), GW_LEVEL_ALERT);
	block(s, 16, 32, 2.5); /* h - 0.49 */
	assert_int_equal(gw_alarmstate_state(s), GW_LEVEL_ALERT);
	block(s, 32, 48, 2.4); /* h - 1.09 */
	assert_int_equal(gw_alarmstate_state(s), GW_LEVEL_OK);
	block(s, 48, 64, 3.8); /* h - 0.29: not enough to raise */
	assert_int_equal(gw_alarmstate_state(s), GW_LEVEL_OK);
	gw_alarmstate_free(s);
}

static void test_ack(void **state)
{
	struct gw_alarmstate *s = make(&shipped);

	(void)state;
	assert_int_equal(gw_alarmstate_ack(s), -ENOENT);
	assert_true(block(s, 0, 16, 6));
	assert_int_equal(gw_alarmstate_state(s), GW_LEVEL_ALERT);
	assert_int_equal(gw_alarmstate_ack(s), 0);
	assert_true(gw_alarmstate_acked(s));
	/* latched while the condition lasts */
	assert_false(block(s, 16, 32, 7));
	assert_true(gw_alarmstate_acked(s));
	assert_int_equal(gw_alarmstate_age(s), 1);
	/* a worse condition is new: the ack is dropped */
	assert_true(block(s, 32, 48, 45));
	assert_int_equal(gw_alarmstate_state(s), GW_LEVEL_DANGER);
	assert_false(gw_alarmstate_acked(s));
	assert_int_equal(gw_alarmstate_ack(s), 0);
	/* stepping down keeps the ack of the worse level */
	block(s, 48, 64, 6);
	assert_int_equal(gw_alarmstate_state(s), GW_LEVEL_ALERT);
	assert_true(gw_alarmstate_acked(s));
	/* clearing releases it: the next alarm is unacknowledged */
	for (int i = 0; i < 4; i++) /* S: h + 3, h + 0.5, 0, 0 */
		block(s, 64 + 16 * i, 80 + 16 * i, i == 1 ? 0.5 : 0);
	assert_int_equal(gw_alarmstate_state(s), GW_LEVEL_OK);
	assert_false(gw_alarmstate_acked(s));
	assert_true(gw_alarmstate_quiet(s));
	block(s, 128, 144, 6);
	assert_int_equal(gw_alarmstate_state(s), GW_LEVEL_ALERT);
	assert_false(gw_alarmstate_acked(s));
	gw_alarmstate_free(s);
}

static void test_inherit(void **state)
{
	struct gw_alarmstate *old = make(&shipped), *s = make(&shipped);

	(void)state;
	block(old, 0, 16, 8);
	gw_alarmstate_ack(old);
	gw_alarmstate_inherit(s, old);
	assert_int_equal(gw_alarmstate_state(s), GW_LEVEL_ALERT);
	assert_true(gw_alarmstate_acked(s));
	assert_float_equal(gw_alarmstate_alert_stat(s, 0), 5, 1e-12);
	/* the end of the data counted came along: [8, 24] brings 8 s */
	block(s, 8, 24, 5);
	assert_float_equal(gw_alarmstate_alert_stat(s, 0), 6, 1e-12);
	gw_alarmstate_free(s);
	gw_alarmstate_free(old);
}

/* xorshift64* and Box-Muller: a seeded standard normal, the same on every machine */
static uint64_t rng = 0x9e3779b97f4a7c15ULL;

static double uniform(void)
{
	rng ^= rng >> 12;
	rng ^= rng << 25;
	rng ^= rng >> 27;
	return ((double)((rng * 0x2545f4914f6cdd1dULL) >> 11) + 0.5) / 9007199254740992.0;
}

static double normal(void)
{
	return sqrt(-2 * log(uniform())) * cos(2 * M_PI * uniform());
}

/* Raises from ok per hour of healthy blocks of len_s; hop_half: a block every len_s / 2,
 * each the sum of two independent halves (z = (a + b) / sqrt 2), as overlapping blocks are. */
static double measured_rate(double design_per_h, double hours, double len_s, bool hop_half)
{
	struct gw_alarmstate_opts o = shipped;

	o.false_alarms_per_h = design_per_h;
	struct gw_alarmstate *s = make(&o);
	const double hop = hop_half ? len_s / 2 : len_s;
	const long n = (long)(hours * 3600 / hop);
	double half[3] = { normal(), normal(), normal() }, z[3];
	long raises = 0;

	for (long i = 0; i < n; i++) {
		for (int c = 0; c < 3; c++) {
			if (hop_half) {
				const double next = normal();

				z[c] = (half[c] + next) / M_SQRT2;
				half[c] = next;
			} else {
				z[c] = normal();
			}
		}
		const enum gw_level was = gw_alarmstate_state(s);

		gw_alarmstate_update(s, &(struct gw_alarmstate_block){ hop * (double)i,
			hop * (double)i + len_s, z, NULL });
		raises += was == GW_LEVEL_OK && gw_alarmstate_state(s) > GW_LEVEL_OK;
	}
	gw_alarmstate_free(s);
	return (double)raises / hours;
}

/* The design rate, measured: 60-200 expected false alarms each, within a factor of 1.5.
 * (Siegmund's approximation holds for thresholds of about 1 and more: with 16 s units,
 * design rates of 0.01 per hour and below.) Overlapping blocks, weighted by their hop, and
 * blocks shorter than the unit never exceed the design: they stay below it (a large
 * excursion must last over two blocks that share data, which is rarer than over one unit
 * block; a short block's z must clear k + h / sqrt(l)), here within a factor of 30. */
static void test_false_alarm_rate(void **state)
{
	const struct { double design, hours, len_s; bool overlap; } run[] = {
		{ 0.01, 20000, 16, false }, { 0.01, 20000, 16, true }, { 0.001, 60000, 16, false },
		{ 1, 500, 4, false },
	};

	(void)state;
	for (size_t i = 0; i < sizeof run / sizeof run[0]; i++) {
		const double r = measured_rate(run[i].design, run[i].hours, run[i].len_s,
					       run[i].overlap);
		const bool below = run[i].overlap || run[i].len_s < 16;

		print_message("design %g/h, %g s blocks%s: measured %.4g/h over %g h\n",
			      run[i].design, run[i].len_s, run[i].overlap ? " overlapping by half" : "",
			      r, run[i].hours);
		if (!(r > run[i].design / (below ? 30 : 1.5) && r < run[i].design * 1.5))
			fail_msg("design %g false alarms per hour, measured %g", run[i].design, r);
	}
}

/* Blocks until component 0 leaves ok, z ~ N(shift, 1) per unit block; limit when never. */
static int delay(double shift, int limit)
{
	struct gw_alarmstate *s = make(&shipped);
	int n = 0;

	while (gw_alarmstate_level(s, 0) == GW_LEVEL_OK && n < limit) {
		const double z[3] = { shift + normal(), normal(), normal() };

		gw_alarmstate_update(s, &(struct gw_alarmstate_block){ 16.0 * n, 16.0 * (n + 1), z,
								       NULL });
		n++;
	}
	if (gw_alarmstate_level(s, 0) == GW_LEVEL_OK)
		n = limit + 1;
	gw_alarmstate_free(s);
	return n;
}

/* A shift of 3 sigma (mu = k: Delta = 0, a walk without drift): Siegmund's ARL1 = (h +
 * 1.166)^2 = 10.8 blocks for the shipped h; the mean of 2000 runs within 25 %. A shift of
 * 6 sigma (alert_z, the shift the statistic is tuned to: ARL1 = 0.98 blocks): every one of
 * 2000 runs within 3 ARL1 rounded up (3 blocks). */
static void test_detection_delay(void **state)
{
	const double arl3 = gw_alarmstate_arl(SHIPPED_H, 3, 3), arl6 = gw_alarmstate_arl(SHIPPED_H, 3, 6);
	const int runs = 2000, limit6 = (int)ceil(3 * arl6);
	double sum = 0;

	(void)state;
	assert_float_equal(arl3, (SHIPPED_H + 1.166) * (SHIPPED_H + 1.166), 1e-9);
	assert_true(arl6 > 0.9 && arl6 < 1.1);
	for (int r = 0; r < runs; r++) {
		const int n = delay(3, 1000);

		if (n > 1000)
			fail_msg("run %d: a 3 sigma shift not detected in 1000 blocks", r);
		sum += n;
	}
	print_message("3 sigma: mean delay %.2f blocks, Siegmund %.2f\n", sum / runs, arl3);
	assert_true(fabs(sum / runs - arl3) < 0.25 * arl3);
	for (int r = 0; r < runs; r++)
		if (delay(6, limit6) > limit6)
			fail_msg("run %d: a 6 sigma shift not detected within %d blocks", r, limit6);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_bad_options),
		cmocka_unit_test(test_threshold),
		cmocka_unit_test(test_hand_sequence),
		cmocka_unit_test(test_weights),
		cmocka_unit_test(test_nan_ignored),
		cmocka_unit_test(test_danger),
		cmocka_unit_test(test_hysteresis),
		cmocka_unit_test(test_ack),
		cmocka_unit_test(test_inherit),
		cmocka_unit_test(test_false_alarm_rate),
		cmocka_unit_test(test_detection_delay),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
