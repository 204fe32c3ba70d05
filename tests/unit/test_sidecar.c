/* Sidecar JSON: round trip through a file, path derivation, malformed input. */
#include <errno.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <cmocka.h>

#include "conf/config.h"
#include "gw_test_tmp.h"
#include "io/sidecar.h"

static char tmpdir[PATH_MAX];
static char err[GW_ERR_MAX];

static void write_text(const char *path, const char *text)
{
	FILE *f = fopen(path, "w");

	assert_non_null(f);
	fputs(text, f);
	fclose(f);
}

static void test_path_for(void **state)
{
	char out[64];

	(void)state;
	assert_int_equal(gw_sidecar_path_for("run.wav", out, sizeof out), 0);
	assert_string_equal(out, "run.json");
	assert_int_equal(gw_sidecar_path_for("/a.b/run", out, sizeof out), 0);
	assert_string_equal(out, "/a.b/run.json");
	assert_int_equal(gw_sidecar_path_for("x/run.rf64", out, sizeof out), 0);
	assert_string_equal(out, "x/run.json");
	assert_int_equal(gw_sidecar_path_for("a-very-long-name.wav", out, 8), -ENAMETOOLONG);
}

static void test_round_trip(void **state)
{
	struct gw_config cfg;
	struct gw_chanmap back = { 0 };
	struct gw_sidecar s, r;
	char path[PATH_MAX];

	(void)state;
	assert_int_equal(gw_config_load_string("[sensor.x]\nchannel = 0\nsensitivity_mv_per_g = 101.3\n"
					       "angle_deg = 45\n[sensor.y]\nchannel = 2\n"
					       "sensitivity_mv_per_g = 98.68\n[tacho]\nchannel = 3\n"
					       "pulses_per_rev = 2\nshaft = carrier\n",
					       "t.conf", &cfg, err), 0);
	gw_config_sidecar(&cfg, 51200, &s);
	assert_int_equal(s.n_channels, 4);
	assert_int_equal(s.channel[1].kind, GW_CHANNEL_OTHER);
	snprintf(s.condition, sizeof s.condition, "spall");
	snprintf(s.profile, sizeof s.profile, "steady:890");
	gw_test_path(tmpdir, "rec.json", path, sizeof path);
	assert_int_equal(gw_sidecar_write(path, &s, err), 0);
	assert_int_equal(gw_sidecar_read(path, &r, err), 0);
	assert_true(r.rate == 51200);
	assert_string_equal(r.condition, "spall");
	assert_string_equal(r.profile, "steady:890");
	assert_int_equal(r.n_channels, 4);
	assert_string_equal(r.channel[0].name, "x");
	assert_true(r.channel[0].sensitivity_mv_per_g == 101.3);
	assert_true(r.channel[0].angle_deg == 45);
	assert_int_equal(r.channel[3].kind, GW_CHANNEL_TACHO);
	assert_int_equal(r.channel[3].pulses_per_rev, 2);
	assert_int_equal(r.channel[3].shaft, GW_SHAFT_CARRIER);

	assert_int_equal(gw_sidecar_apply(&r, &back, err), 0);
	assert_int_equal(back.n_sensors, 2);
	assert_int_equal(back.sensor[1].channel, 2);
	assert_string_equal(back.sensor[1].name, "y");
	assert_true(back.has_tacho);
	assert_int_equal(back.tacho.channel, 3);
	unlink(path);
}

static void expect_bad(const char *text, const char *needle)
{
	struct gw_sidecar s;
	char path[PATH_MAX];

	gw_test_path(tmpdir, "bad.json", path, sizeof path);
	write_text(path, text);
	assert_int_equal(gw_sidecar_read(path, &s, err), -EINVAL);
	if (!strstr(err, needle))
		fail_msg("'%s' lacks '%s'", err, needle);
	unlink(path);
}

static void test_malformed(void **state)
{
	struct gw_sidecar s;

	(void)state;
	assert_int_equal(gw_sidecar_read("/nonexistent.json", &s, err), -ENOENT);
	expect_bad("{\"rate\": 1000,\n \"channels\": [}", "bad.json:2: ");
	expect_bad("[]", "expected an object");
	expect_bad("{\"rate\": -5, \"channels\": [{\"name\":\"a\",\"kind\":\"other\"}]}", "out of range");
	expect_bad("{\"rate\": 1000, \"channels\": []}", "1 to 64 channels");
	expect_bad("{\"rate\": 1000, \"channels\": [{\"name\":\"a\",\"kind\":\"accel\"}]}",
		   "channels[0]: an accel needs");
	expect_bad("{\"rate\": 1000, \"channels\": [{\"name\":\"a\",\"kind\":\"other\"},"
		   "{\"name\":\"t\",\"kind\":\"tacho\",\"pulses_per_rev\":0}]}", "channels[1]: a tacho");
	expect_bad("{\"rate\": 1000, \"channels\": [{\"name\":\"t\",\"kind\":\"tacho\","
		   "\"pulses_per_rev\":1,\"shaft\":\"ring\"}]}", "shaft must be");
	expect_bad("{\"rate\": 1000, \"channels\": [{\"name\":\"a\",\"kind\":\"mic\"}]}", "kind must be");
	expect_bad("{\"rate\": 1000, \"rate\": 2000, \"channels\": []}", "duplicate");
}

static int setup(void **state)
{
	(void)state;
	return gw_test_tmpdir(tmpdir, sizeof tmpdir, "sidecar");
}

static int teardown(void **state)
{
	(void)state;
	return rmdir(tmpdir);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_path_for),
		cmocka_unit_test(test_round_trip),
		cmocka_unit_test(test_malformed),
	};

	return cmocka_run_group_tests(tests, setup, teardown);
}
