/* The config parser: the shipped file, defaults, and every kind of bad input with its line. */
#include <errno.h>
#include <fcntl.h>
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

static struct gw_config cfg;
static char err[GW_ERR_MAX];

/* Parse text and require failure with a message that starts with prefix and contains needle. */
static void expect_error(const char *text, const char *prefix, const char *needle)
{
	int r = gw_config_load_string(text, "t.conf", &cfg, err);

	if (r >= 0)
		fail_msg("accepted:\n%s", text);
	if (strncmp(err, prefix, strlen(prefix)) != 0 || !strstr(err, needle))
		fail_msg("message '%s' lacks '%s' ... '%s'", err, prefix, needle);
}

static void test_shipped_file(void **state)
{
	const char *src = getenv("GW_SRCDIR");
	char path[4096];

	(void)state;
	snprintf(path, sizeof path, "%s/etc/gearwatch.conf", src ? src : ".");
	assert_int_equal(gw_config_load(path, &cfg, err), 0);
	assert_int_equal(cfg.gearbox.zs, 16);
	assert_int_equal(cfg.gearbox.zp, 24);
	assert_int_equal(cfg.gearbox.zr, 65);
	assert_int_equal(cfg.gearbox.n_planets, 3);
	assert_int_equal(cfg.gearbox.held, GW_MEMBER_RING);
	assert_int_equal(cfg.gearbox.input, GW_MEMBER_SUN);
	assert_true(cfg.n_sensors >= 1);
	assert_true(cfg.has_tacho);
	assert_int_equal(cfg.tacho.shaft, GW_SHAFT_INPUT);
}

/* A user's file can be this short: everything else is a documented default. */
static void test_minimal_file(void **state)
{
	(void)state;
	assert_int_equal(gw_config_load_string("[sensor.a]\nchannel = 3\nsensitivity_mv_per_g = 100\n"
					       "[tacho]\nchannel = 0\npulses_per_rev = 60\n",
					       "t.conf", &cfg, err), 0);
	assert_int_equal(cfg.n_sensors, 1);
	assert_string_equal(cfg.sensor[0].name, "a");
	assert_int_equal(cfg.sensor[0].channel, 3);
	assert_true(cfg.sensor[0].angle_deg == 0.0);
	assert_int_equal(cfg.tacho.pulses_per_rev, 60);
	assert_true(cfg.tacho.threshold_v == 2.5);
	assert_int_equal(cfg.gearbox.zr, 65);
	assert_true(cfg.gearbox.module_mm == 4.2);
	assert_ptr_equal(gw_config_sensor_by_channel(&cfg, 3), &cfg.sensor[0]);
	assert_null(gw_config_sensor_by_channel(&cfg, 1));
	/* empty file: the rig's gearbox, no sensors, no tacho */
	assert_int_equal(gw_config_load_string("", "t.conf", &cfg, err), 0);
	assert_false(cfg.has_tacho);
	assert_int_equal(cfg.n_sensors, 0);
}

static void test_syntax(void **state)
{
	(void)state;
	/* comments, inline comments, blank lines, indentation, CRLF */
	assert_int_equal(gw_config_load_string("# c\n; c\n\n  [gearbox]\r\n  planets = 3 ; inline\r\n"
					       "\theld = ring\n", "t.conf", &cfg, err), 0);
	expect_error("[gearbox]\nplanets = 3\nthis line has no equals\n", "t.conf:3: ", "syntax");
	expect_error("planets = 3\n", "t.conf:1: ", "outside any section");
	expect_error("[gearbox\nplanets = 3\n", "t.conf:1: ", "']'");
}

static void test_unknown(void **state)
{
	(void)state;
	expect_error("[gearbox]\nplanets = 3\n\n[gears]\n", "t.conf:4: ", "unknown section [gears]");
	expect_error("[gearbox]\nplanet = 3\n", "t.conf:2: ", "unknown key 'planet'");
	expect_error("[gearbox]\nplanet = 3\n", "t.conf:2: ", "valid: sun_teeth");
	expect_error("[sensor]\nchannel = 1\n", "t.conf:1: ", "unknown section [sensor]");
	expect_error("[tacho.x]\nchannel = 1\n", "t.conf:1: ", "unknown section [tacho.x]");
	expect_error("[sensor.a b]\nchannel = 1\n", "t.conf:1: ", "sensor name");
	/* the k-of-n keys of an older gearwatch: what replaced them, not the list */
	expect_error("[diagnosis]\nalert_z = 6\npersist_k = 2\n", "t.conf:3: ",
		     "'persist_k' in [diagnosis] is no longer a key");
	expect_error("[diagnosis]\npersist_n = 3\n", "t.conf:2: ",
		     "set false_alarms_per_h (and evidence_unit_s) instead");
}

static void test_duplicates(void **state)
{
	(void)state;
	expect_error("[gearbox]\nplanets = 3\nsun_teeth = 16\nplanets = 3\n", "t.conf:4: ",
		     "duplicate key 'planets' in [gearbox] (first at line 2)");
	expect_error("[tacho]\nchannel = 1\npulses_per_rev = 1\n[tacho]\n", "t.conf:4: ",
		     "duplicate section [tacho] (first at line 1)");
	expect_error("[sensor.a]\nchannel = 0\nsensitivity_mv_per_g = 1\n"
		     "[sensor.a]\nchannel = 1\nsensitivity_mv_per_g = 1\n",
		     "t.conf:4: ", "duplicate section [sensor.a]");
}

static void test_types_and_ranges(void **state)
{
	(void)state;
	expect_error("[gearbox]\nsun_teeth = sixteen\n", "t.conf:2: ", "expected an integer");
	expect_error("[gearbox]\nsun_teeth = 16.5\n", "t.conf:2: ", "expected an integer");
	expect_error("[gearbox]\nmodule_mm = 4,2\n", "t.conf:2: ", "expected a number");
	expect_error("[gearbox]\nmodule_mm = nan\n", "t.conf:2: ", "expected a number");
	expect_error("[gearbox]\nmodule_mm =\n", "t.conf:2: ", "expected a number");
	expect_error("[gearbox]\nheld = planet\n", "t.conf:2: ", "expected sun, ring or carrier");
	expect_error("[tacho]\nchannel = 0\npulses_per_rev = 1\nshaft = output\n", "t.conf:4: ",
		     "expected input or carrier");
	expect_error("[gearbox]\nplanets = 0\n", "t.conf:2: ", "out of range [1, 12]");
	expect_error("[gearbox]\npressure_angle_deg = 60\n", "t.conf:2: ", "out of range");
	expect_error("[sensor.a]\nchannel = -1\nsensitivity_mv_per_g = 100\n", "t.conf:2: ",
		     "out of range");
	expect_error("[tacho]\nchannel = 0\npulses_per_rev = 99999999999999999999\n", "t.conf:3: ",
		     "expected an integer");
}

static void test_required(void **state)
{
	(void)state;
	expect_error("[gearbox]\n\n[sensor.acc]\nchannel = 0\n", "t.conf:3: ",
		     "[sensor.acc]: missing required key 'sensitivity_mv_per_g'");
	expect_error("[tacho]\nchannel = 1\n", "t.conf:1: ", "missing required key 'pulses_per_rev'");
	expect_error("[tacho]\npulses_per_rev = 1\n", "t.conf:1: ", "missing required key 'channel'");
}

static void test_geometry(void **state)
{
	(void)state;
	expect_error("[gearbox]\nsun_teeth = 16\nring_teeth = 70\n", "t.conf:3: ",
		     "do not fit the ring");
	expect_error("[gearbox]\nsun_teeth = 16\nplanets = 4\n", "t.conf:3: ",
		     "4 planets cannot be equally spaced");
	expect_error("[gearbox]\nheld = sun\ninput = sun\n", "t.conf:2: ", "held member");
	expect_error("[gearbox]\naddendum_coeff = 0.5\n", "t.conf:2: ", "contact ratio below 1");
	expect_error("[sensor.a]\nchannel = 1\nsensitivity_mv_per_g = 1\n"
		     "[sensor.b]\nchannel = 1\nsensitivity_mv_per_g = 1\n",
		     "t.conf:5: ", "channel 1 is already used by [sensor.a]");
	expect_error("[sensor.a]\nchannel = 1\nsensitivity_mv_per_g = 1\n"
		     "[tacho]\nchannel = 1\npulses_per_rev = 1\n", "t.conf:5: ", "the tacho's");
}

static void test_files(void **state)
{
	char dir[PATH_MAX], path[PATH_MAX];
	int fd;

	(void)state;
	assert_int_equal(gw_config_load("/nonexistent/gearwatch.conf", &cfg, err), -ENOENT);
	assert_string_equal(err, "/nonexistent/gearwatch.conf: cannot open: no such file");
	assert_true(gw_config_load("/", &cfg, err) < 0);
	assert_non_null(strstr(err, "/: "));

	assert_int_equal(gw_test_tmpdir(dir, sizeof dir, "config"), 0);
	fd = open(gw_test_path(dir, "bad.conf", path, sizeof path),
		  O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
	assert_true(fd >= 0);
	assert_true(write(fd, "[gearbox]\n\nplanets = x\n", 23) == 23);
	close(fd);
	assert_int_equal(gw_config_load(path, &cfg, err), -EINVAL);
	assert_non_null(strstr(err, ":3: planets: expected an integer"));
	assert_int_equal(strncmp(err, path, strlen(path)), 0);
}

/* A line longer than inih's buffer is an error, not a silently truncated value. */
static void test_long_line(void **state)
{
	char text[1024];

	(void)state;
	snprintf(text, sizeof text, "[gearbox]\nplanets = 3 %0*d\n", 400, 0);
	expect_error(text, "t.conf:2: ", "longer than");
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_shipped_file),  cmocka_unit_test(test_minimal_file),
		cmocka_unit_test(test_syntax),        cmocka_unit_test(test_unknown),
		cmocka_unit_test(test_duplicates),    cmocka_unit_test(test_types_and_ranges),
		cmocka_unit_test(test_required),      cmocka_unit_test(test_geometry),
		cmocka_unit_test(test_files),         cmocka_unit_test(test_long_line),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
