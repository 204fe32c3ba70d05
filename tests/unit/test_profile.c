/* Speed profiles: specs, CSV files and the integrated angle against hand-computed values. */
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <cmocka.h>

#include "gw_test_tmp.h"
#include "profile.h"

static void test_steady(void **state)
{
	struct gw_profile *p;
	char err[GW_ERR_MAX];
	size_t cur = 0;

	(void)state;
	assert_int_equal(gw_profile_parse("steady:890", &p, err), 0);
	assert_true(fabs(gw_profile_rpm(p, 3.0) - 890) < 1e-12);
	assert_true(fabs(gw_profile_revs(p, 6.0, &cur) - 89.0) < 1e-9);
	assert_true(gw_profile_natural_duration_s(p) == 0);
	assert_string_equal(gw_profile_spec(p), "steady:890");
	gw_profile_free(p);
}

/* 0 -> 1000 rpm in 10 s: revs(t) = 1000/60 t^2 / 20, 83.33 at 10 s, then 16.67 rev/s. */
static void test_ramp(void **state)
{
	struct gw_profile *p;
	char err[GW_ERR_MAX];
	size_t cur = 0;

	(void)state;
	assert_int_equal(gw_profile_parse("ramp:0:1000:10", &p, err), 0);
	assert_true(fabs(gw_profile_rpm(p, 5) - 500) < 1e-9);
	assert_true(fabs(gw_profile_revs(p, 5, &cur) - 1000.0 / 60 * 25 / 20) < 1e-9);
	assert_true(fabs(gw_profile_revs(p, 10, &cur) - 1000.0 / 60 * 5) < 1e-9);
	assert_true(fabs(gw_profile_revs(p, 12, &cur) - (1000.0 / 60 * 5 + 2000.0 / 60)) < 1e-9);
	/* an earlier time after a later one: the cursor is only a hint */
	assert_true(fabs(gw_profile_revs(p, 5, &cur) - 1000.0 / 60 * 25 / 20) < 1e-9);
	assert_true(gw_profile_natural_duration_s(p) == 10);
	assert_true(gw_profile_max_rpm(p) == 1000);
	gw_profile_free(p);
}

static void test_bad_specs(void **state)
{
	static const char *const bad[] = {
		"steady", "steady:", "steady:-5", "steady:abc", "steady:1e9", "ramp:0:1000",
		"ramp:0:1000:0", "ramp:0::10", "ramp:0:1000:10:5", "csv:", "sine:3", "",
		"csv:/nonexistent/profile.csv",
	};
	struct gw_profile *p;
	char err[GW_ERR_MAX];

	(void)state;
	for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
		if (gw_profile_parse(bad[i], &p, err) == 0)
			fail_msg("'%s' was accepted", bad[i]);
		assert_null(p);
		assert_true(strlen(err) > 10);
	}
}

/* TEXT in a new file, NUMBER.csv in the test's directory */
static char *write_temp(const char *text)
{
	static char dir[PATH_MAX], path[PATH_MAX];
	static int files;
	char name[32];
	int fd;

	if (!dir[0])
		assert_int_equal(gw_test_tmpdir(dir, sizeof dir, "profile"), 0);
	snprintf(name, sizeof name, "%d.csv", files++);
	fd = open(gw_test_path(dir, name, path, sizeof path), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC,
		  0600);
	assert_true(fd >= 0);
	assert_true(write(fd, text, strlen(text)) == (ssize_t)strlen(text));
	close(fd);
	return path;
}

static void test_csv(void **state)
{
	char spec[PATH_MAX + 8], err[GW_ERR_MAX];
	struct gw_profile *p;
	size_t cur = 0;
	char *path = write_temp("time_s,rpm\n# run-up\n0, 0\n\n2,600\n4 ,600\r\n");

	(void)state;
	snprintf(spec, sizeof spec, "csv:%s", path);
	assert_int_equal(gw_profile_parse(spec, &p, err), 0);
	assert_true(fabs(gw_profile_rpm(p, 1) - 300) < 1e-12);
	/* 0-2 s: 10 rev/s ramp -> 10 rev; 2-4 s: 20 rev; after 4 s held at 10 rev/s */
	assert_true(fabs(gw_profile_revs(p, 2, &cur) - 10) < 1e-9);
	assert_true(fabs(gw_profile_revs(p, 4, &cur) - 30) < 1e-9);
	assert_true(fabs(gw_profile_revs(p, 5, &cur) - 40) < 1e-9);
	assert_true(gw_profile_natural_duration_s(p) == 4);
	gw_profile_free(p);
}

/* A long table queried out of order and in order gives the same, exact integral:
 * rpm = 60 * i at t = i (i = 0..999), revs(t) = t^2 / 2. */
static void test_csv_long(void **state)
{
	char *text = malloc(1000 * 24), spec[PATH_MAX + 8], err[GW_ERR_MAX];
	size_t used = 0, cur = 0;
	struct gw_profile *p;

	(void)state;
	for (int i = 0; i < 1000; i++)
		used += (size_t)sprintf(text + used, "%d,%d\n", i, 60 * i);
	char *path = write_temp(text);

	snprintf(spec, sizeof spec, "csv:%s", path);
	assert_int_equal(gw_profile_parse(spec, &p, err), 0);
	for (double t = 0; t < 999; t += 0.37)
		assert_true(fabs(gw_profile_revs(p, t, &cur) - t * t / 2) < 1e-6 * (1 + t * t));
	for (double t = 998; t > 0; t -= 7.3) {
		size_t none = 0;

		assert_true(fabs(gw_profile_revs(p, t, &none) - t * t / 2) < 1e-6 * (1 + t * t));
		assert_true(fabs(gw_profile_revs(p, t, &cur) - t * t / 2) < 1e-6 * (1 + t * t));
	}
	gw_profile_free(p);
	free(text);
}

/* Each malformed file is reported with its line. */
static void test_csv_errors(void **state)
{
	static const struct {
		const char *text, *expect;
	} cases[] = {
		{ "0,0\n1,abc\n", ":2: expected numbers" },
		{ "0,0\n1,100\n1,200\n", ":3: time 1 s must be" },
		{ "0,0\n1;100\n", ":2: expected two comma-separated fields" },
		{ "0,0\n1,100,3\n", ":2: expected two" },
		{ "0,-5\n", ":1: speed -5 rpm is out of range" },
		{ "time,rpm\n", "no 'time_s,rpm' rows" },
		{ "", "no 'time_s,rpm' rows" },
		{ "0,0\nrpm,time\n", ":2: expected numbers" },
	};
	char spec[PATH_MAX + 8], err[GW_ERR_MAX];
	struct gw_profile *p;

	(void)state;
	for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
		char *path = write_temp(cases[i].text);

		snprintf(spec, sizeof spec, "csv:%s", path);
		assert_int_equal(gw_profile_parse(spec, &p, err), -EINVAL);
		if (!strstr(err, cases[i].expect) || !strstr(err, path))
			fail_msg("case %zu: '%s' lacks '%s'", i, err, cases[i].expect);
	}
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_steady),
		cmocka_unit_test(test_ramp),
		cmocka_unit_test(test_bad_specs),
		cmocka_unit_test(test_csv),
		cmocka_unit_test(test_csv_long),
		cmocka_unit_test(test_csv_errors),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
