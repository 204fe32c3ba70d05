/* Alarm state machine: thresholds, hysteresis, k-of-n persistence, acknowledge. */
#include <errno.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "diag/alarmstate.h"

static struct gw_alarmstate *make(double alert, double danger, double hyst, int k, int n)
{
	struct gw_alarmstate_opts o = { alert, danger, hyst, k, n };
	struct gw_alarmstate *s = NULL;

	assert_int_equal(gw_alarmstate_new(&o, &s), 0);
	return s;
}

static void feed(struct gw_alarmstate *s, const double *v, size_t n, const int *expect)
{
	for (size_t i = 0; i < n; i++) {
		gw_alarmstate_update(s, v[i]);
		if ((int)gw_alarmstate_state(s) != expect[i])
			fail_msg("block %zu (value %g): state %s, expected %s", i, v[i],
				 gw_level_name(gw_alarmstate_state(s)),
				 gw_level_name((enum gw_level)expect[i]));
	}
}

static void test_bad_options(void **state)
{
	struct gw_alarmstate *s = NULL;
	const struct gw_alarmstate_opts bad[] = {
		{ 5, 4, 0, 1, 1 }, { 4, 5, -1, 1, 1 }, { 4, 5, 0, 0, 1 }, { 4, 5, 0, 3, 2 },
		{ 4, 5, 0, 1, GW_ALARMSTATE_MAX_N + 1 }, { NAN, 5, 0, 1, 1 },
	};

	(void)state;
	for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++)
		assert_int_equal(gw_alarmstate_new(&bad[i], &s), -EINVAL);
}

/* 2 of 3: one bad block never alarms; two in three do; two bad in a row survive one good. */
static void test_k_of_n(void **state)
{
	struct gw_alarmstate *s = make(5, 10, 0, 2, 3);
	const double v[] = { 1, 7, 1, 1, 7, 1, 7, 1, 1, 7, 7, 1, 1 };
	const int e[] = { 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 1, 1, 0 };

	(void)state;
	feed(s, v, 13, e);
	gw_alarmstate_free(s);
}

/* Danger needs its own persistence; the state steps down through alert. */
static void test_danger_and_step_down(void **state)
{
	struct gw_alarmstate *s = make(5, 10, 0, 2, 3);
	const double v[] = { 12, 12, 12, 6, 6, 6, 1, 1, 1 };
	const int e[] = { 0, 2, 2, 2, 1, 1, 1, 0, 0 };

	(void)state;
	feed(s, v, 9, e);
	gw_alarmstate_free(s);
}

/* Hysteresis: once alert at 5, values down to 3 (5 - 2) keep it; 2.9 clears it. */
static void test_hysteresis(void **state)
{
	struct gw_alarmstate *s = make(5, 10, 2, 1, 1);
	const double v[] = { 4.9, 5, 3.1, 3, 2.9, 4.9, 5 };
	const int e[] = { 0, 1, 1, 1, 0, 0, 1 };

	(void)state;
	feed(s, v, 7, e);
	gw_alarmstate_free(s);
}

/* NAN blocks (not diagnosed) neither raise nor clear nor count. */
static void test_nan_ignored(void **state)
{
	struct gw_alarmstate *s = make(5, 10, 0, 2, 2);
	const double v[] = { 7, NAN, NAN, 7, NAN, 1, NAN, 1 };
	const int e[] = { 0, 0, 0, 1, 1, 0, 0, 0 };

	(void)state;
	feed(s, v, 8, e);
	assert_false(gw_alarmstate_update(s, NAN));
	gw_alarmstate_free(s);
}

static void test_ack(void **state)
{
	struct gw_alarmstate *s = make(5, 10, 0, 1, 1);

	(void)state;
	assert_int_equal(gw_alarmstate_ack(s), -ENOENT);
	assert_true(gw_alarmstate_update(s, 6));
	assert_int_equal(gw_alarmstate_state(s), GW_LEVEL_ALERT);
	assert_int_equal(gw_alarmstate_ack(s), 0);
	assert_true(gw_alarmstate_acked(s));
	/* latched while the condition lasts */
	assert_false(gw_alarmstate_update(s, 7));
	assert_true(gw_alarmstate_acked(s));
	assert_int_equal(gw_alarmstate_age(s), 1);
	/* a worse condition is new: the ack is dropped */
	assert_true(gw_alarmstate_update(s, 11));
	assert_int_equal(gw_alarmstate_state(s), GW_LEVEL_DANGER);
	assert_false(gw_alarmstate_acked(s));
	assert_int_equal(gw_alarmstate_ack(s), 0);
	/* stepping down keeps the ack of the worse level */
	gw_alarmstate_update(s, 6);
	assert_int_equal(gw_alarmstate_state(s), GW_LEVEL_ALERT);
	assert_true(gw_alarmstate_acked(s));
	/* clearing releases it: the next alarm is unacknowledged */
	assert_true(gw_alarmstate_update(s, 1));
	assert_false(gw_alarmstate_acked(s));
	gw_alarmstate_update(s, 6);
	assert_int_equal(gw_alarmstate_state(s), GW_LEVEL_ALERT);
	assert_false(gw_alarmstate_acked(s));
	gw_alarmstate_free(s);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_bad_options),
		cmocka_unit_test(test_k_of_n),
		cmocka_unit_test(test_danger_and_step_down),
		cmocka_unit_test(test_hysteresis),
		cmocka_unit_test(test_nan_ignored),
		cmocka_unit_test(test_ack),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
