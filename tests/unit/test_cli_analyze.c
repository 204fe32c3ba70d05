/* `gearwatch analyze` end to end: a WAV and its sidecar written here with libsndfile, the real
 * binary ($GW_BUILD/gearwatch) run on them; exit codes, JSON keys, CSV headers, messages. */
#include <errno.h>
#include <jansson.h>
#include <math.h>
#include <setjmp.h>
#include <sndfile.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>
#include <cmocka.h>

#include "conf/config.h"
#include "gw_test_tmp.h"
#include "io/sidecar.h"
#include "signals.h"

static char dir[256], wav[300], shortwav[300], bin[512];

static void write_wav(const char *path, double dur_s)
{
	struct sig s = { .fs = 25600, .rpm0 = 890, .rpm1 = 890, .dur_s = dur_s, .ppr = 1,
			 .n_lines = 2,
			 .line = { { .carrier_order = 65, .amp_ms2 = 1, .am_order = 3, .am_depth = 0.2 },
				   { .carrier_order = 12.1875, .amp_ms2 = 0.2 } } };
	size_t n;
	float *x = sig_render(&s, &n), *y = malloc(n * 3 * sizeof(float));
	SF_INFO info = { .samplerate = 25600, .channels = 3,
			 .format = SF_FORMAT_WAV | SF_FORMAT_FLOAT };
	SNDFILE *f = sf_open(path, SFM_WRITE, &info);

	assert_non_null(f);
	for (size_t i = 0; i < n; i++) {
		y[3 * i] = x[2 * i];
		y[3 * i + 1] = 0.5f * x[2 * i];
		y[3 * i + 2] = x[2 * i + 1];
	}
	assert_int_equal(sf_writef_float(f, y, (sf_count_t)n), (sf_count_t)n);
	sf_close(f);
	free(x);
	free(y);

	struct gw_sidecar sc = { .rate = 25600, .n_channels = 3 };
	char side[320], err[GW_ERR_MAX];

	snprintf(sc.condition, sizeof sc.condition, "healthy");
	snprintf(sc.profile, sizeof sc.profile, "steady:890");
	sc.channel[0] = (struct gw_channel_desc){ .name = "ring_a", .kind = GW_CHANNEL_ACCEL,
						  .sensitivity_mv_per_g = SIG_MV_PER_G };
	sc.channel[1] = (struct gw_channel_desc){ .name = "ring_b", .kind = GW_CHANNEL_ACCEL,
						  .sensitivity_mv_per_g = SIG_MV_PER_G / 2,
						  .angle_deg = 90 };
	sc.channel[2] = (struct gw_channel_desc){ .name = "tacho", .kind = GW_CHANNEL_TACHO,
						  .pulses_per_rev = 1, .shaft = GW_SHAFT_INPUT,
						  .threshold_v = 2.5 };
	assert_int_equal(gw_sidecar_path_for(path, side, sizeof side), 0);
	assert_int_equal(gw_sidecar_write(side, &sc, err), 0);
}

static int setup(void **state)
{
	const char *b = getenv("GW_BUILD");

	(void)state;
	snprintf(bin, sizeof bin, "%s/gearwatch", b ? b : "build");
	if (gw_test_tmpdir(dir, sizeof dir, "analyze") < 0)
		return -1;
	gw_test_path(dir, "rec.wav", wav, sizeof wav);
	gw_test_path(dir, "short.wav", shortwav, sizeof shortwav);
	write_wav(wav, 20);
	write_wav(shortwav, 3);
	return 0;
}

static int teardown(void **state)
{
	(void)state;
	return gw_test_tmpdir_remove(dir);
}

/* Run "gearwatch analyze ARGS" with stdout and stderr to files; returns the exit status. */
static int run(const char *args)
{
	char cmd[4096];

	snprintf(cmd, sizeof cmd, "'%s' analyze %s >'%s/out' 2>'%s/err'", bin, args, dir, dir);
	int st = system(cmd);

	return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

static char *slurp(const char *name)
{
	char path[400];
	static char buf[1 << 20];

	snprintf(path, sizeof path, "%s/%s", dir, name);
	FILE *f = fopen(path, "r");

	assert_non_null(f);
	size_t n = fread(buf, 1, sizeof buf - 1, f);

	buf[n] = '\0';
	fclose(f);
	return buf;
}

static void test_json(void **state)
{
	char args[1024];
	json_error_t e;

	(void)state;
	snprintf(args, sizeof args, "'%s' --json", wav);
	assert_int_equal(run(args), 0);
	json_t *root = json_loads(slurp("out"), 0, &e);

	if (!root)
		fail_msg("JSON: %s at line %d", e.text, e.line);
	const char *keys[] = { "file", "rate_hz", "duration_s", "channel_map", "reference",
			       "blocks", "rpm", "tacho", "order_lines", "features",
			       "accelerometers", "block_list" };

	for (size_t i = 0; i < sizeof keys / sizeof keys[0]; i++)
		if (!json_object_get(root, keys[i]))
			fail_msg("no key %s", keys[i]);
	assert_float_equal(json_real_value(json_object_get(json_object_get(root, "rpm"), "min")),
			   890, 1);
	json_t *l0 = json_array_get(json_object_get(root, "order_lines"), 0);

	assert_float_equal(json_real_value(json_object_get(l0, "order")), 65, 0.01);
	assert_float_equal(json_real_value(json_object_get(l0, "amplitude")), 1, 0.01);
	json_t *f = json_object_get(root, "features");
	const char *fk[] = { "rpm_mean", "ring_a.rms", "ring_a.vel_rms", "ring_a.fm4",
			     "ring_a.sb_planet_db", "ring_b.sb_pp_db", "ring_b.na4" };

	for (size_t i = 0; i < sizeof fk / sizeof fk[0]; i++)
		if (!json_is_real(json_object_get(f, fk[i])))
			fail_msg("no feature %s", fk[i]);
	/* ring_b is recorded at half the volts with half the sensitivity: the same m/s^2 */
	assert_float_equal(json_real_value(json_object_get(f, "ring_b.rms")),
			   json_real_value(json_object_get(f, "ring_a.rms")), 1e-3);
	json_t *a0 = json_array_get(json_object_get(root, "accelerometers"), 0);

	assert_string_equal(json_string_value(json_object_get(a0, "name")), "ring_a");
	assert_true(json_is_real(json_object_get(json_object_get(a0, "tsa"), "fm4")));
	json_t *ring = json_object_get(json_object_get(a0, "sideband_families"), "ring");

	assert_true(json_is_array(json_object_get(ring, "lines")));
	json_decref(root);
}

static void test_text_and_csv(void **state)
{
	char args[1024];

	(void)state;
	snprintf(args, sizeof args, "'%s' --orders '%s/o.csv' --map '%s/m.csv'", wav, dir, dir);
	assert_int_equal(run(args), 0);
	const char *out = slurp("out");

	assert_non_null(strstr(out, "speed: 8"));
	assert_non_null(strstr(out, "strongest order lines"));
	assert_non_null(strstr(out, "TSA metrics"));
	assert_non_null(strstr(out, "ring_a.fm4"));
	const char *o = slurp("o.csv");

	assert_int_equal(strncmp(o, "order,amplitude\n", 16), 0);
	/* the row of order 65 (bin 65 * 48) holds the line */
	const char *row = strstr(o, "\n65,");

	assert_non_null(row);
	assert_float_equal(atof(row + 4), 1.0, 0.01);
	const char *m = slurp("m.csv");

	assert_int_equal(strncmp(m, "rpm,order,amplitude\n", 20), 0);
	assert_non_null(strchr(m + 20, '\n'));
	snprintf(args, sizeof args, "'%s' --ref input", wav);
	assert_int_equal(run(args), 0);
	assert_non_null(strstr(slurp("out"), "reference input"));
}

static void test_errors(void **state)
{
	char args[1024];

	(void)state;
	assert_int_equal(run(""), 2);
	assert_non_null(strstr(slurp("err"), "FILE is required"));
	snprintf(args, sizeof args, "'%s' --ref sun", wav);
	assert_int_equal(run(args), 2);
	assert_non_null(strstr(slurp("err"), "--ref expects carrier or input"));
	snprintf(args, sizeof args, "'%s' --bogus", wav);
	assert_int_equal(run(args), 2);
	snprintf(args, sizeof args, "'%s' extra", wav);
	assert_int_equal(run(args), 2);
	snprintf(args, sizeof args, "'%s/none.wav'", dir);
	assert_int_equal(run(args), 1);
	assert_non_null(strstr(slurp("err"), "none.wav"));
	assert_int_equal(run(shortwav), 1);
	assert_non_null(strstr(slurp("err"), "no complete analysis block"));
	/* a malformed sidecar is reported, not ignored */
	char side[400];

	snprintf(side, sizeof side, "%s/short.json", dir);
	FILE *f = fopen(side, "w");

	assert_non_null(f);
	fputs("{ \"rate\": 25600, \"channels\": [ { \"kind\": 3 } ] }\n", f);
	fclose(f);
	assert_int_equal(run(shortwav), 1);
	assert_non_null(strstr(slurp("err"), "short.json"));
	assert_int_equal(run("--help"), 0);
	assert_non_null(strstr(slurp("out"), "usage: gearwatch analyze"));
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_json),
		cmocka_unit_test(test_text_and_csv),
		cmocka_unit_test(test_errors),
	};

	return cmocka_run_group_tests(tests, setup, teardown);
}
