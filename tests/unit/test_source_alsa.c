/* The ALSA driver through ALSA's file plugin (type file, slave.pcm null, infile raw samples)
 * in a private ALSA_CONFIG_PATH. The plugin does not pace and reads zeros after the end of
 * its file, so the test counts frames. */
#include <alsa/asoundlib.h>
#include <errno.h>
#include <pthread.h>
#include <sched.h>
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
#include "source.h"

#define FRAMES 4000
#define CH 3
#define BLOCK 512

static char dir[PATH_MAX], raw_path[PATH_MAX], conf_path[PATH_MAX];

/* The private configuration: "gwtest" is the file plugin, or (two_channels) a device that
 * can give two channels only. Written beside and renamed over: alsa-lib rereads a changed
 * file at the next snd_pcm_open, and tells a change by inode and mtime. */
static int write_conf(bool two_channels)
{
	char tmp[sizeof conf_path + 4];
	FILE *f;

	snprintf(tmp, sizeof tmp, "%s.new", conf_path);
	f = fopen(tmp, "w");
	if (!f)
		return -1;
	/* "null" must be defined here: alsa.conf is not read */
	fprintf(f, "pcm.null { type null }\n");
	if (two_channels)
		fprintf(f, "pcm.gwtest {\n type multi\n slaves.a { pcm null channels 2 }\n"
			   " bindings.0 { slave a channel 0 }\n bindings.1 { slave a channel 1 }\n}\n");
	else
		fprintf(f, "pcm.gwtest {\n type file\n slave.pcm null\n file \"/dev/null\"\n"
			   " infile \"%s\"\n format \"raw\"\n}\n", raw_path);
	return fclose(f) == 0 ? rename(tmp, conf_path) : -1;
}

static int setup(void **state)
{
	FILE *f;

	(void)state;
	if (gw_test_tmpdir(dir, sizeof dir, "alsa") < 0)
		return -1;
	gw_test_path(dir, "in.raw", raw_path, sizeof raw_path);
	gw_test_path(dir, "asound.conf", conf_path, sizeof conf_path);
	f = fopen(raw_path, "wb");
	for (int i = 0; i < FRAMES; i++) {
		int16_t s[CH] = { (int16_t)(i % 30000), (int16_t)-(i % 30000), 16384 };

		fwrite(s, sizeof s, 1, f);
	}
	fclose(f);
	if (write_conf(false) < 0)
		return -1;
	setenv("ALSA_CONFIG_PATH", conf_path, 1);
	return 0;
}

static int teardown(void **state)
{
	(void)state;
	snd_config_update_free_global();
	return 0;
}

static void open_source(struct gw_source *s)
{
	char err[GW_ERR_MAX] = "";
	struct gw_config cfg;

	gw_config_defaults(&cfg);
	cfg.source.type = GW_SOURCE_ALSA;
	snprintf(cfg.source.device, sizeof cfg.source.device, "gwtest");
	cfg.source.rate = 25600;
	cfg.source.channels = CH;
	cfg.source.format = GW_FMT_S16_LE;
	cfg.source.period_frames = 256;
	cfg.source.buffer_frames = 1024;
	cfg.source.full_scale_v = 10.0;
	gw_source_init(s, &cfg);
	assert_ptr_equal(s->ops, &gw_source_alsa_ops);
	if (s->ops->open(s, err) < 0)
		fail_msg("open: %s", err);
	assert_int_equal(s->channels, CH);
	assert_true(s->rate == 25600);
}

/* Read one block, waiting on the PCM's descriptors as the acquisition thread does. */
static int read_block(struct gw_source *s, struct gw_block *b)
{
	for (int tries = 0; tries < 1000; tries++) {
		struct pollfd p[8];
		int r = s->ops->read(s, b), n;

		if (r != 0)
			return r;
		n = s->ops->poll_fds(s, p, 8);
		poll(p, (nfds_t)n, 10);
	}
	return -ETIMEDOUT;
}

static void test_capture(void **state)
{
	struct gw_source s;
	float data[BLOCK * CH];
	struct gw_block b = { .capacity = BLOCK, .channels = CH, .data = data };
	uint64_t frames = 0;

	(void)state;
	open_source(&s);
	while (frames < FRAMES) {
		b.n_frames = 0;
		assert_int_equal(read_block(&s, &b), 1);
		assert_int_equal(b.first_frame, frames);
		assert_false(b.gap_before);
		for (uint32_t k = 0; k < b.n_frames && frames + k < FRAMES; k++) {
			const int i = (int)(frames + k);

			assert_float_equal(data[k * CH], 10.0 * (i % 30000) / 32768, 1e-5);
			assert_float_equal(data[k * CH + 1], -10.0 * (i % 30000) / 32768, 1e-5);
			assert_float_equal(data[k * CH + 2], 5.0, 1e-6);
		}
		frames += b.n_frames;
	}
	s.ops->close(&s);
}

/* An injected overrun goes through the real snd_pcm_recover: counted, next block a gap. */
static void test_xrun(void **state)
{
	struct gw_source s;
	float data[BLOCK * CH];
	struct gw_block b = { .capacity = BLOCK, .channels = CH, .data = data };
	bool gap_seen = false;

	(void)state;
	setenv("GEARWATCHD_TEST_ALSA_FAULT", "xrun:3", 1);
	open_source(&s);
	unsetenv("GEARWATCHD_TEST_ALSA_FAULT");
	for (int i = 0; i < 4; i++) {
		b.n_frames = 0;
		b.gap_before = false;
		assert_int_equal(read_block(&s, &b), 1);
		gap_seen |= b.gap_before;
	}
	assert_int_equal(s.stats.xruns, 1);
	assert_true(gap_seen);
	s.ops->close(&s);
}

/* A lost device is reported to the caller, which reopens it. */
static void test_lost(void **state)
{
	struct gw_source s;
	float data[BLOCK * CH];
	struct gw_block b = { .capacity = BLOCK, .channels = CH, .data = data };

	(void)state;
	setenv("GEARWATCHD_TEST_ALSA_FAULT", "lost:1", 1);
	open_source(&s);
	unsetenv("GEARWATCHD_TEST_ALSA_FAULT");
	assert_int_equal(read_block(&s, &b), -ENODEV);
	assert_non_null(strstr(s.err, "gwtest"));
	s.ops->close(&s);
}

/* What the main loop does with a source the acquisition thread reopens: plain reads of
 * rate and channels, unlocked. */
struct shape_reader {
	const struct gw_source *s;
	bool started, stop;       /* atomic */
	bool changed;
};

static void *read_shape(void *arg)
{
	struct shape_reader *rd = arg;

	__atomic_store_n(&rd->started, true, __ATOMIC_RELEASE);
	while (!__atomic_load_n(&rd->stop, __ATOMIC_ACQUIRE))
		if (rd->s->rate != 25600 || rd->s->channels != CH)
			rd->changed = true;
	return NULL;
}

/* Reopened from another thread than the one reading the shape (a data race for
 * ThreadSanitizer, make tsan, if the driver wrote rate or channels again): a device that
 * can no longer give the first open's channels fails the reopen; once it can, the reopen
 * works at the first open's rate and channels. */
static void test_reopen(void **state)
{
	struct gw_source s;
	struct shape_reader rd = { .s = &s };
	float data[BLOCK * CH];
	struct gw_block b = { .capacity = BLOCK, .channels = CH, .data = data };
	char err[GW_ERR_MAX] = "";
	pthread_t t;

	(void)state;
	open_source(&s);
	assert_int_equal(pthread_create(&t, NULL, read_shape, &rd), 0);
	while (!__atomic_load_n(&rd.started, __ATOMIC_ACQUIRE))
		sched_yield();
	s.ops->close(&s);
	assert_int_equal(write_conf(true), 0);
	assert_true(s.ops->open(&s, err) < 0);
	assert_non_null(strstr(err, "refuses [source] channels (S16_LE 25600 Hz x 3)"));
	assert_int_equal(write_conf(false), 0);
	err[0] = '\0';
	if (s.ops->open(&s, err) < 0)
		fail_msg("reopen: %s", err);
	assert_int_equal(read_block(&s, &b), 1);
	assert_int_equal(b.n_frames, BLOCK);
	__atomic_store_n(&rd.stop, true, __ATOMIC_RELEASE);
	pthread_join(t, NULL);
	assert_false(rd.changed);
	assert_true(s.rate == 25600);
	assert_int_equal(s.channels, CH);
	s.ops->close(&s);
}

static void test_bad_device(void **state)
{
	struct gw_source s;
	struct gw_config cfg;
	char err[GW_ERR_MAX] = "";

	(void)state;
	gw_config_defaults(&cfg);
	cfg.source.type = GW_SOURCE_ALSA;
	snprintf(cfg.path, sizeof cfg.path, "t.conf");
	snprintf(cfg.source.device, sizeof cfg.source.device, "nosuchpcm");
	gw_source_init(&s, &cfg);
	assert_true(s.ops->open(&s, err) < 0);
	assert_non_null(strstr(err, "t.conf: [source] device: cannot open ALSA PCM 'nosuchpcm'"));
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_capture), cmocka_unit_test(test_xrun),
		cmocka_unit_test(test_lost),    cmocka_unit_test(test_reopen),
		cmocka_unit_test(test_bad_device),
	};
	return cmocka_run_group_tests(tests, setup, teardown);
}
