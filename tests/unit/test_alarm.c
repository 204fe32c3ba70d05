/* Threshold alarms: levels, persistence, baseline dB, inheritance on reload. */
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>
#include <cmocka.h>

#include "alarm.h"
#include "gw_test_tmp.h"

static struct gw_config cfg;
static char err[GW_ERR_MAX];

static bool block(struct gw_alarms *a, const char *name, double v)
{
	gw_alarms_begin(a);
	gw_alarms_feature(a, "other", 1e9);
	gw_alarms_feature(a, name, v);
	return gw_alarms_end(a);
}

static void test_levels_and_persistence(void **state)
{
	struct gw_alarms *a;

	(void)state;
	assert_int_equal(gw_config_load_string("[alarm.k]\nfeature = x.kurtosis\nalert = 4\n"
					       "danger = 6\npersist_blocks = 2\n", "t.conf", &cfg, err), 0);
	assert_int_equal(gw_alarms_new(&cfg, NULL, &a, err), 0);
	assert_int_equal(gw_alarms_state(a), GW_LEVEL_OK);
	assert_false(block(a, "x.kurtosis", 7));   /* one block is not enough */
	assert_false(block(a, "x.kurtosis", 3));   /* and resets the count */
	assert_false(block(a, "x.kurtosis", 5));
	assert_true(block(a, "x.kurtosis", 4.0));  /* two alert blocks: >= alert */
	assert_int_equal(gw_alarms_state(a), GW_LEVEL_ALERT);
	assert_int_equal(gw_alarms_previous(a), GW_LEVEL_OK);
	assert_false(block(a, "x.kurtosis", NAN)); /* ignored */
	assert_false(block(a, "y", 100));          /* another feature */
	assert_false(block(a, "x.kurtosis", 6));
	assert_true(block(a, "x.kurtosis", 9));
	assert_int_equal(gw_alarms_state(a), GW_LEVEL_DANGER);

	json_t *rules = gw_alarms_rules_json(a);

	assert_int_equal(json_array_size(rules), 1);
	assert_string_equal(json_string_value(json_object_get(json_array_get(rules, 0), "level")),
			    "danger");
	json_decref(rules);

	/* a reload keeps the level of a rule of the same name */
	struct gw_alarms *b;

	assert_int_equal(gw_alarms_new(&cfg, NULL, &b, err), 0);
	gw_alarms_inherit(b, a);
	assert_int_equal(gw_alarms_state(b), GW_LEVEL_DANGER);
	gw_alarms_free(a);
	gw_alarms_free(b);
}

static void test_over_baseline(void **state)
{
	char dir[PATH_MAX], path[PATH_MAX];
	int fd;
	const char text[] = "{\"schema\":1,\"features\":{\"x.rms\":0.5,\"x.neg\":-1,\"s\":\"t\","
			    "\"x.sb_planet_db\":-60}}";
	struct gw_featref *bl;
	struct gw_alarms *a;

	(void)state;
	assert_int_equal(gw_test_tmpdir(dir, sizeof dir, "alarm"), 0);
	fd = open(gw_test_path(dir, "baseline.json", path, sizeof path),
		  O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
	assert_true(fd >= 0);
	assert_int_equal(write(fd, text, sizeof text - 1), (ssize_t)(sizeof text - 1));
	close(fd);
	assert_int_equal(gw_featref_load(path, &bl, err), 0);
	assert_int_equal(gw_config_load_string("[alarm.r]\nfeature = x.rms\nalert = 6\ndanger = 12\n"
					       "over_baseline = true\npersist_blocks = 1\n",
					       "t.conf", &cfg, err), 0);
	assert_int_equal(gw_alarms_new(&cfg, bl, &a, err), 0);
	assert_false(block(a, "x.rms", 0.99));     /* 5.9 dB */
	assert_true(block(a, "x.rms", 1.0));       /* 6.02 dB */
	assert_int_equal(gw_alarms_state(a), GW_LEVEL_ALERT);
	assert_true(block(a, "x.rms", 2.0));       /* 12.04 dB */
	assert_int_equal(gw_alarms_state(a), GW_LEVEL_DANGER);
	gw_alarms_free(a);
	/* no positive baseline value: refused with the rule's line */
	assert_int_equal(gw_config_load_string("\n[alarm.n]\nfeature = x.neg\nalert = 1\n"
					       "danger = 2\nover_baseline = yes\n", "t.conf", &cfg, err), 0);
	assert_int_equal(gw_alarms_new(&cfg, bl, &a, err), -EINVAL);
	if (!strstr(err, "t.conf:2: [alarm.n]"))
		fail_msg("%s", err);
	assert_int_equal(gw_alarms_new(&cfg, NULL, &a, err), -EINVAL);
	/* a dB feature (negative, like every sideband level) rises by a difference */
	assert_int_equal(gw_config_load_string("[alarm.sb]\nfeature = x.sb_planet_db\nalert = 6\n"
					       "danger = 20\nover_baseline = true\npersist_blocks = 1\n",
					       "t.conf", &cfg, err), 0);
	assert_int_equal(gw_alarms_new(&cfg, bl, &a, err), 0);
	assert_false(block(a, "x.sb_planet_db", -55));  /* 5 dB over */
	assert_true(block(a, "x.sb_planet_db", -53.5)); /* 6.5 dB over */
	assert_int_equal(gw_alarms_state(a), GW_LEVEL_ALERT);
	assert_true(block(a, "x.sb_planet_db", -39));   /* 21 dB over */
	assert_int_equal(gw_alarms_state(a), GW_LEVEL_DANGER);
	gw_alarms_free(a);
	gw_featref_free(bl);
}

static void test_config_errors(void **state)
{
	(void)state;
	assert_int_equal(gw_config_load_string("[alarm.k]\nfeature = f\nalert = 5\ndanger = 4\n",
					       "t.conf", &cfg, err), -EINVAL);
	assert_string_equal(err, "t.conf:4: [alarm.k]: danger (4) must not be below alert (5)");
	assert_int_equal(gw_config_load_string("[alarm.k]\nfeature = f\nalert = 5\n", "t.conf",
					       &cfg, err), -EINVAL);
	assert_non_null(strstr(err, "missing required key 'danger'"));
	assert_int_equal(gw_config_load_string("[alarm.k]\nfeature = f\nalert = 1\ndanger = 2\n"
					       "[alarm.k]\n", "t.conf", &cfg, err), -EINVAL);
	assert_non_null(strstr(err, "t.conf:5: duplicate section [alarm.k]"));
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_levels_and_persistence),
		cmocka_unit_test(test_over_baseline),
		cmocka_unit_test(test_config_errors),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
