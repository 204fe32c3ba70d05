/* common/recording: volts from float and 16-bit PCM WAVs written here with libsndfile,
 * non-finite samples replaced and counted, the channel map from the sidecar or the config,
 * and the refusals with their messages. */
#include <errno.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <sndfile.h>
#include <cmocka.h>

#include "conf/config.h"
#include "gw_test_tmp.h"
#include "io/recording.h"
#include "io/sidecar.h"

#define RATE 25600
#define CH 3
#define FRAMES 4

static char tmpdir[PATH_MAX];
static char err[GW_ERR_MAX];
static char path[PATH_MAX];

/* accel on channel 0, tacho on channel 2 of the 3-channel files below */
static const char conf_text[] = "[sensor.conf_a]\nchannel = 0\nsensitivity_mv_per_g = 100\n"
				"[tacho]\nchannel = 2\npulses_per_rev = 1\n";

static const char *tmp_path(const char *name)
{
	return gw_test_path(tmpdir, name, path, sizeof path);
}

static void write_wav(const char *file, int subformat, const void *frames, sf_count_t n)
{
	SF_INFO info = { .samplerate = RATE, .channels = CH, .format = SF_FORMAT_WAV | subformat };
	SNDFILE *sf = sf_open(file, SFM_WRITE, &info);

	assert_non_null(sf);
	if (subformat == SF_FORMAT_FLOAT)
		assert_int_equal(sf_writef_float(sf, frames, n), n);
	else
		assert_int_equal(sf_writef_short(sf, frames, n), n);
	assert_int_equal(sf_close(sf), 0);
}

static void load_conf(struct gw_config *cfg, const char *extra)
{
	char text[1024];

	snprintf(text, sizeof text, "%s%s", conf_text, extra);
	assert_int_equal(gw_config_load_string(text, "t.conf", cfg, err), 0);
}

static void write_sidecar(const char *wav, double rate, size_t n_channels)
{
	struct gw_sidecar sc = { .rate = rate, .n_channels = n_channels };
	char side[PATH_MAX];

	snprintf(sc.condition, sizeof sc.condition, "spall");
	for (size_t i = 0; i < n_channels; i++)
		sc.channel[i].kind = GW_CHANNEL_OTHER;
	snprintf(sc.channel[0].name, sizeof sc.channel[0].name, "tacho");
	sc.channel[0].kind = GW_CHANNEL_TACHO;
	sc.channel[0].pulses_per_rev = 1;
	sc.channel[0].threshold_v = 2.5;
	snprintf(sc.channel[1].name, sizeof sc.channel[1].name, "side_a");
	sc.channel[1].kind = GW_CHANNEL_ACCEL;
	sc.channel[1].sensitivity_mv_per_g = 50;
	for (size_t i = 2; i < n_channels; i++)
		snprintf(sc.channel[i].name, sizeof sc.channel[i].name, "x%zu", i);
	assert_int_equal(gw_sidecar_path_for(wav, side, sizeof side), 0);
	assert_int_equal(gw_sidecar_write(side, &sc, err), 0);
}

static int setup(void **state)
{
	(void)state;
	return gw_test_tmpdir(tmpdir, sizeof tmpdir, "recording");
}

static int teardown(void **state)
{
	(void)state;
	return gw_test_tmpdir_remove(tmpdir);
}

/* Float files are volts whatever full_scale_v; NaN and infinities become 0 and are counted. */
static void test_float_volts_and_bad_samples(void **state)
{
	const float in[FRAMES * CH] = { 0.25f, -1.5f, 5.0f,  NAN,  2.0f,  0.0f,
					-3.0f, INFINITY, 0.0f, 1.0f, -INFINITY, 4.0f };
	float out[FRAMES * CH + CH];
	const struct gw_recording_info *info;
	struct gw_recording *rec;
	uint64_t bad = 7;

	(void)state;
	write_wav(tmp_path("f.wav"), SF_FORMAT_FLOAT, in, FRAMES);
	assert_int_equal(gw_recording_open(path, 10.0, &rec, err), 0);
	info = gw_recording_info(rec);
	assert_true(info->is_float);
	assert_int_equal(info->rate_hz, RATE);
	assert_int_equal(info->channels, CH);
	assert_int_equal(info->frames, FRAMES);
	assert_int_equal(gw_recording_read(rec, out, FRAMES + 1, &bad, err), FRAMES);
	assert_int_equal(bad, 7 + 3);   /* added to, not reset */
	for (size_t i = 0; i < FRAMES * CH; i++)
		if (isfinite(in[i]))
			assert_true(out[i] == in[i]);
		else
			assert_true(out[i] == 0.0f);
	assert_int_equal(gw_recording_read(rec, out, FRAMES, &bad, err), 0);
	/* seek back: the same volts again */
	assert_int_equal(gw_recording_seek(rec, 1), 0);
	assert_int_equal(gw_recording_read(rec, out, 1, &bad, err), 1);
	assert_true(out[1] == 2.0f);
	assert_int_equal(bad, 11);
	gw_recording_close(rec);
}

/* 16-bit PCM: +/-1.0 at full scale times full_scale_v (16384 / 32768 = 0.5). */
static void test_pcm16_scaled_by_full_scale(void **state)
{
	const int16_t in[FRAMES * CH] = { 16384, -16384, 0,     -32768, 8192, 1,
					  4096,  -8192,  32767, 0,      0,    -1 };
	float out[FRAMES * CH];
	struct gw_recording *rec;
	uint64_t bad = 0;

	(void)state;
	write_wav(tmp_path("p.wav"), SF_FORMAT_PCM_16, in, FRAMES);
	assert_int_equal(gw_recording_open(path, 10.0, &rec, err), 0);
	assert_false(gw_recording_info(rec)->is_float);
	assert_int_equal(gw_recording_read(rec, out, FRAMES, &bad, err), FRAMES);
	assert_int_equal(bad, 0);
	assert_float_equal(out[0], 5.0, 1e-6);
	assert_float_equal(out[1], -5.0, 1e-6);
	assert_float_equal(out[2], 0.0, 1e-9);
	assert_float_equal(out[3], -10.0, 1e-6);
	assert_float_equal(out[4], 2.5, 1e-6);
	assert_float_equal(out[6], 1.25, 1e-6);
	assert_float_equal(out[7], -2.5, 1e-6);
	assert_float_equal(out[8], 10.0 * 32767 / 32768, 1e-5);
	gw_recording_close(rec);
	/* another full scale, another gain */
	assert_int_equal(gw_recording_open(path, 2.0, &rec, err), 0);
	assert_int_equal(gw_recording_read(rec, out, FRAMES, &bad, err), FRAMES);
	assert_float_equal(out[0], 1.0, 1e-6);
	assert_float_equal(out[3], -2.0, 1e-6);
	gw_recording_close(rec);
}

/* The sidecar's map replaces the config's in auto mode; config mode ignores it; without one
 * auto falls back to the config and sidecar mode refuses. */
static void test_map_sidecar_or_config(void **state)
{
	const int16_t pcm[FRAMES * CH] = { 0 };
	struct gw_recording *rec;
	struct gw_config cfg;

	(void)state;
	write_wav(tmp_path("m.wav"), SF_FORMAT_PCM_16, pcm, FRAMES);
	assert_int_equal(gw_recording_open(path, 1.0, &rec, err), 0);
	load_conf(&cfg, "");
	assert_int_equal(gw_config_map_recording(&cfg, rec, GW_MAP_AUTO, err), 0);
	assert_string_equal(gw_recording_info(rec)->sidecar, "");
	assert_string_equal(cfg.sensor[0].name, "conf_a");
	assert_int_equal(cfg.tacho.channel, 2);
	assert_int_equal(gw_config_check_recording(&cfg, rec, err), 0);
	assert_int_equal(gw_config_map_recording(&cfg, rec, GW_MAP_SIDECAR, err), -ENOENT);
	assert_non_null(strstr(err, "m.json: cannot open"));

	write_sidecar(path, RATE, CH);
	load_conf(&cfg, "");
	assert_int_equal(gw_config_map_recording(&cfg, rec, GW_MAP_CONFIG, err), 0);
	assert_string_equal(gw_recording_info(rec)->sidecar, "");
	assert_string_equal(cfg.sensor[0].name, "conf_a");
	assert_int_equal(gw_config_map_recording(&cfg, rec, GW_MAP_AUTO, err), 0);
	assert_non_null(strstr(gw_recording_info(rec)->sidecar, "/m.json"));
	assert_string_equal(gw_recording_info(rec)->condition, "spall");
	assert_int_equal(cfg.n_sensors, 1);
	assert_string_equal(cfg.sensor[0].name, "side_a");
	assert_int_equal(cfg.sensor[0].channel, 1);
	assert_true(cfg.sensor[0].sensitivity_mv_per_g == 50);
	assert_true(cfg.has_tacho);
	assert_int_equal(cfg.tacho.channel, 0);
	assert_int_equal(gw_config_check_recording(&cfg, rec, err), 0);
	gw_recording_close(rec);
}

static void test_refusals(void **state)
{
	const int16_t pcm[FRAMES * CH] = { 0 };
	struct gw_recording *rec = (struct gw_recording *)&rec;
	struct gw_config cfg;

	(void)state;
	assert_int_equal(gw_recording_open(tmp_path("none.wav"), 1.0, &rec, err), -EINVAL);
	assert_null(rec);
	assert_non_null(strstr(err, "none.wav: cannot read as a recording: "));

	write_wav(tmp_path("r.wav"), SF_FORMAT_PCM_16, pcm, FRAMES);
	assert_int_equal(gw_recording_open(path, 1.0, &rec, err), 0);
	/* a sidecar with one channel more than the file */
	write_sidecar(path, RATE, CH + 1);
	load_conf(&cfg, "");
	assert_int_equal(gw_config_map_recording(&cfg, rec, GW_MAP_AUTO, err), -EINVAL);
	if (!strstr(err, "r.json: 4 channels but ") || !strstr(err, "r.wav has 3"))
		fail_msg("message: %s", err);
	assert_string_equal(cfg.sensor[0].name, "conf_a");   /* cfg left alone */
	/* a sidecar at another rate */
	write_sidecar(path, 48000, CH);
	assert_int_equal(gw_config_map_recording(&cfg, rec, GW_MAP_AUTO, err), -EINVAL);
	assert_non_null(strstr(err, "r.json: rate 48000 Hz but"));
	assert_non_null(strstr(err, "r.wav is at 25600 Hz"));
	assert_int_equal(unlink(tmp_path("r.json")), 0);

	/* the config's map beyond the file */
	assert_int_equal(gw_config_map_recording(&cfg, rec, GW_MAP_AUTO, err), 0);
	load_conf(&cfg, "[sensor.far]\nchannel = 7\nsensitivity_mv_per_g = 100\n");
	assert_int_equal(gw_config_check_recording(&cfg, rec, err), -EINVAL);
	assert_non_null(strstr(err, "r.wav has 3 channel(s) but sensor 'far' is on channel 7 "
				    "(t.conf)"));
	assert_int_equal(gw_config_load_string("[sensor.a]\nchannel = 0\nsensitivity_mv_per_g = 1\n"
					       "[tacho]\nchannel = 3\npulses_per_rev = 1\n",
					       "t.conf", &cfg, err), 0);
	assert_int_equal(gw_config_check_recording(&cfg, rec, err), -EINVAL);
	assert_non_null(strstr(err, "r.wav has 3 channel(s) but the tacho is on channel 3"));
	assert_int_equal(gw_config_load_string("[sensor.a]\nchannel = 0\nsensitivity_mv_per_g = 1\n",
					       "t.conf", &cfg, err), 0);
	assert_int_equal(gw_config_check_recording(&cfg, rec, err), -EINVAL);
	assert_non_null(strstr(err, "t.conf: the channel map needs an accelerometer and a tacho"));
	gw_recording_close(rec);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_float_volts_and_bad_samples),
		cmocka_unit_test(test_pcm16_scaled_by_full_scale),
		cmocka_unit_test(test_map_sidecar_or_config),
		cmocka_unit_test(test_refusals),
	};

	return cmocka_run_group_tests(tests, setup, teardown);
}
