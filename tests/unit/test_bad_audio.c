/* Bad recordings through the daemon's replay source (libsndfile): empty, truncated in the
 * header and in the data, wrong channel count against the sidecar and between files, NaN and
 * infinite samples, absurd headers (0 or 1000 channels, rate 0, bits 7, data size 4 GiB).
 * Start-up errors must name the file and say what is wrong; run-time damage must be counted
 * and never crash, hang or change the samples that were fine. */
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
#include <cmocka.h>

#include "gw_test_tmp.h"
#include "source.h"

static char tmpdir[PATH_MAX];
static char err[GW_ERR_MAX];

struct wav {
	uint16_t tag;          /* 1 PCM, 3 IEEE float */
	uint16_t channels;
	uint32_t rate;
	uint16_t bits;
	uint32_t data_size;    /* as claimed in the header */
};

static void put16(FILE *f, uint16_t v)
{
	fputc(v & 255, f);
	fputc(v >> 8, f);
}

static void put32(FILE *f, uint32_t v)
{
	put16(f, (uint16_t)(v & 0xFFFF));
	put16(f, (uint16_t)(v >> 16));
}

/* A canonical 44-byte header and then len payload bytes; cut > 0 keeps only cut bytes. */
static char *write_wav(const char *name, const struct wav *w, const void *payload, size_t len,
		       long cut)
{
	static char path[4][PATH_MAX];
	static int slot;
	char *p = path[slot++ % 4];
	FILE *f;

	gw_test_path(tmpdir, name, p, sizeof path[0]);
	f = fopen(p, "w+");
	assert_non_null(f);
	fputs("RIFF", f);
	put32(f, 36 + w->data_size);
	fputs("WAVEfmt ", f);
	put32(f, 16);
	put16(f, w->tag);
	put16(f, w->channels);
	put32(f, w->rate);
	put32(f, w->rate * w->channels * w->bits / 8);
	put16(f, (uint16_t)(w->channels * w->bits / 8));
	put16(f, w->bits);
	fputs("data", f);
	put32(f, w->data_size);
	if (len)
		assert_int_equal(fwrite(payload, 1, len, f), len);
	assert_int_equal(fflush(f), 0);
	if (cut > 0)
		assert_int_equal(ftruncate(fileno(f), cut), 0);
	fclose(f);
	return p;
}

static struct gw_source *source_for(const char *paths, enum gw_channel_map map)
{
	struct gw_source *s = malloc(sizeof *s);
	struct gw_config cfg;

	assert_non_null(s);
	gw_config_defaults(&cfg);
	snprintf(cfg.path, sizeof cfg.path, "test.conf");
	snprintf(cfg.source.path, sizeof cfg.source.path, "%s", paths);
	cfg.source.realtime = false;
	cfg.source.channel_map = map;
	gw_source_init(s, &cfg);
	assert_ptr_equal(s->ops, &gw_source_replay_ops);
	return s;
}

/* Read everything; returns the frames delivered, *last the final read's result. */
static uint64_t drain(struct gw_source *s, float *all, size_t cap_frames, int *last)
{
	float buf[256 * GW_MAX_STREAM_CHANNELS];
	uint64_t total = 0;
	int r;

	do {
		struct gw_block blk = { .capacity = 256, .channels = (uint32_t)s->channels, .data = buf };

		r = s->ops->read(s, &blk);
		assert_true(r == 1 || r < 0);
		assert_int_equal(blk.first_frame, total);
		for (size_t i = 0; i < (size_t)blk.n_frames * (size_t)s->channels; i++) {
			assert_true(isfinite(buf[i]));
			if (all && total * (size_t)s->channels + i < cap_frames * (size_t)s->channels)
				all[total * (size_t)s->channels + i] = buf[i];
		}
		total += blk.n_frames;
	} while (r == 1 && total < 10000000);
	*last = r;
	return total;
}

static void assert_open_fails(const char *path, const char *want)
{
	struct gw_source *s = source_for(path, GW_MAP_CONFIG);

	err[0] = '\0';
	assert_true(s->ops->open(s, err) < 0);
	if (!strstr(err, want) || strncmp(err, path, strlen(path)) != 0)
		fail_msg("message '%s' lacks '%s' or does not start with %s", err, want, path);
	free(s);
}

static void test_empty_and_missing(void **state)
{
	char path[PATH_MAX];

	(void)state;
	gw_test_path(tmpdir, "empty.wav", path, sizeof path);
	fclose(fopen(path, "w"));
	assert_open_fails(path, "cannot read as a recording");
	gw_test_path(tmpdir, "none.wav", path, sizeof path);
	assert_open_fails(path, "cannot read as a recording");
	/* no path at all: the config is to blame */
	struct gw_source *s = source_for("", GW_MAP_CONFIG);

	assert_int_equal(s->ops->open(s, err), -EINVAL);
	assert_non_null(strstr(err, "test.conf: [source] path: required for type = replay"));
	free(s);
}

static void test_truncated(void **state)
{
	const struct wav w = { .tag = 1, .channels = 3, .rate = 51200, .bits = 16, .data_size = 6000 };
	int16_t pcm[3000];
	float got[3000];
	int last;

	(void)state;
	for (int i = 0; i < 3000; i++)
		pcm[i] = (int16_t)(i * 7 - 10000);
	/* cut inside the header: refused with the file's name */
	assert_open_fails(write_wav("head.wav", &w, pcm, sizeof pcm, 30), "cannot read as a recording");
	/* cut inside the data, mid-frame: the whole frames there are delivered exactly, then the
	 * end; 44 + 100 frames * 6 bytes + 4 bytes of a partial frame */
	struct gw_source *s = source_for(write_wav("data.wav", &w, pcm, sizeof pcm, 44 + 600 + 4),
					 GW_MAP_CONFIG);

	assert_int_equal(s->ops->open(s, err), 0);
	assert_int_equal(s->channels, 3);
	uint64_t n = drain(s, got, 1000, &last);

	assert_int_equal(last, -ENODATA);
	assert_true(n == 100 || n == 101); /* libsndfile may pad the partial frame with zeros */
	for (int i = 0; i < 300; i++)
		assert_float_equal(got[i], pcm[i] / 32768.0, 1e-7);
	s->ops->close(s);
	free(s);
}

static void test_nonfinite_samples(void **state)
{
	const struct wav w = { .tag = 3, .channels = 2, .rate = 48000, .bits = 32, .data_size = 8 * 64 };
	float pcm[128], got[128];
	int last;

	(void)state;
	for (int i = 0; i < 128; i++)
		pcm[i] = (float)(i - 64) / 64.0f;
	pcm[3] = NAN;
	pcm[50] = INFINITY;
	pcm[51] = -INFINITY;
	struct gw_source *s = source_for(write_wav("nan.wav", &w, pcm, sizeof pcm, 0), GW_MAP_CONFIG);

	assert_int_equal(s->ops->open(s, err), 0);
	assert_int_equal(drain(s, got, 64, &last), 64);
	assert_int_equal(last, -ENODATA);
	assert_int_equal(s->stats.bad_samples, 3);
	for (int i = 0; i < 128; i++)
		assert_float_equal(got[i], (i == 3 || i == 50 || i == 51) ? 0 : pcm[i], 0);
	s->ops->close(s);
	free(s);
}

static void test_channel_count(void **state)
{
	const struct wav w2 = { .tag = 1, .channels = 2, .rate = 51200, .bits = 16, .data_size = 400 };
	const struct wav w3 = { .tag = 1, .channels = 3, .rate = 51200, .bits = 16, .data_size = 600 };
	const struct wav wr = { .tag = 1, .channels = 2, .rate = 25600, .bits = 16, .data_size = 400 };
	int16_t pcm[300] = { 0 };
	char list[2 * PATH_MAX + 2], side[PATH_MAX];
	FILE *f;

	(void)state;
	char *a = write_wav("a.wav", &w2, pcm, 400, 0);
	char *b = write_wav("b.wav", &w3, pcm, 600, 0);
	char *c = write_wav("c.wav", &wr, pcm, 400, 0);

	/* the files of one stream must agree with the first */
	snprintf(list, sizeof list, "%s %s", a, b);
	struct gw_source *s = source_for(list, GW_MAP_CONFIG);

	assert_int_equal(s->ops->open(s, err), -EINVAL);
	assert_non_null(strstr(err, "3 channels; expected 51200 Hz, 2 channels as"));
	free(s);
	snprintf(list, sizeof list, "%s %s", a, c);
	s = source_for(list, GW_MAP_CONFIG);
	assert_int_equal(s->ops->open(s, err), -EINVAL);
	assert_non_null(strstr(err, "25600 Hz, 2 channels; expected 51200 Hz"));
	free(s);
	/* a sidecar describing 3 channels for a 2-channel file */
	gw_test_path(tmpdir, "a.json", side, sizeof side);
	f = fopen(side, "w");
	assert_non_null(f);
	fputs("{\"rate\": 51200, \"channels\": [{\"name\": \"x\", \"kind\": \"accel\", "
	      "\"sensitivity_mv_per_g\": 100}, {\"name\": \"y\", \"kind\": \"other\"}, "
	      "{\"name\": \"t\", \"kind\": \"tacho\", \"pulses_per_rev\": 1}]}", f);
	fclose(f);
	s = source_for(a, GW_MAP_SIDECAR);
	assert_int_equal(s->ops->open(s, err), -EINVAL);
	if (!strstr(err, "a.json: 3 channels but ") || !strstr(err, "a.wav has 2"))
		fail_msg("message: %s", err);
	free(s);
	/* a sidecar at another rate */
	f = fopen(side, "w");
	fputs("{\"rate\": 48000, \"channels\": [{\"name\": \"x\", \"kind\": \"other\"}, "
	      "{\"name\": \"y\", \"kind\": \"other\"}]}", f);
	fclose(f);
	s = source_for(a, GW_MAP_AUTO);
	assert_int_equal(s->ops->open(s, err), -EINVAL);
	assert_non_null(strstr(err, "a.json: rate 48000 Hz but"));
	free(s);
	/* a malformed sidecar is an error even in auto mode (only a missing one falls back) */
	f = fopen(side, "w");
	fputs("{\"rate\": 51200, \"channels\": [", f);
	fclose(f);
	s = source_for(a, GW_MAP_AUTO);
	assert_int_equal(s->ops->open(s, err), -EINVAL);
	assert_non_null(strstr(err, "a.json:1:"));
	free(s);
	unlink(side);
	/* channel_map = sidecar without one */
	s = source_for(a, GW_MAP_SIDECAR);
	assert_int_equal(s->ops->open(s, err), -ENOENT);
	assert_non_null(strstr(err, "a.json: cannot open"));
	free(s);
}

/* Absurd headers: either refused at open with the file named, or read without harm. */
static void test_absurd_headers(void **state)
{
	static const struct wav cases[] = {
		{ .tag = 1, .channels = 0, .rate = 51200, .bits = 16, .data_size = 64 },
		{ .tag = 1, .channels = 1000, .rate = 51200, .bits = 16, .data_size = 64 },
		{ .tag = 1, .channels = 65, .rate = 51200, .bits = 16, .data_size = 130 },
		{ .tag = 1, .channels = 2, .rate = 0, .bits = 16, .data_size = 64 },
		{ .tag = 1, .channels = 2, .rate = 4000000000u, .bits = 16, .data_size = 64 },
		{ .tag = 1, .channels = 2, .rate = 51200, .bits = 7, .data_size = 64 },
		{ .tag = 1, .channels = 2, .rate = 51200, .bits = 0, .data_size = 64 },
		{ .tag = 0x1234, .channels = 2, .rate = 51200, .bits = 16, .data_size = 64 },
		{ .tag = 1, .channels = 2, .rate = 51200, .bits = 16, .data_size = 0xFFFFFFFFu },
		{ .tag = 3, .channels = 2, .rate = 51200, .bits = 16, .data_size = 64 },
	};
	uint8_t payload[256];
	int refused = 0;

	(void)state;
	for (size_t i = 0; i < sizeof payload; i++)
		payload[i] = (uint8_t)(i * 37);
	for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
		char name[32];
		char *p;
		struct gw_source *s;
		int last;

		snprintf(name, sizeof name, "absurd%zu.wav", i);
		p = write_wav(name, &cases[i], payload, sizeof payload, 0);
		s = source_for(p, GW_MAP_CONFIG);
		err[0] = '\0';
		if (s->ops->open(s, err) < 0) {
			if (strncmp(err, p, strlen(p)) != 0)
				fail_msg("case %zu: message '%s' does not name the file", i, err);
			if (getenv("GW_TEST_VERBOSE"))
				printf("case %zu refused: %s\n", i, err);
			refused++;
			free(s);
			continue;
		}
		if (getenv("GW_TEST_VERBOSE"))
			printf("case %zu accepted: %g Hz, %d channels\n", i, s->rate, s->channels);
		/* accepted: it must make sense and end */
		if (!(s->rate >= 1 && s->channels >= 1 && s->channels <= GW_MAX_STREAM_CHANNELS))
			fail_msg("case %zu accepted with rate %g Hz, %d channels", i, s->rate,
				 s->channels);
		assert_true(drain(s, NULL, 0, &last) <= sizeof payload);
		assert_int_equal(last, -ENODATA);
		s->ops->close(s);
		free(s);
	}
	/* 0 and 1000 channels, more than 64 channels, rate 0, an unknown format tag */
	assert_true(refused >= 5);
}

static int setup(void **state)
{
	(void)state;
	return gw_test_tmpdir(tmpdir, sizeof tmpdir, "bad-audio");
}

static int teardown(void **state)
{
	(void)state;
	return gw_test_tmpdir_remove(tmpdir);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_empty_and_missing),
		cmocka_unit_test(test_truncated),
		cmocka_unit_test(test_nonfinite_samples),
		cmocka_unit_test(test_channel_count),
		cmocka_unit_test(test_absurd_headers),
	};

	return cmocka_run_group_tests(tests, setup, teardown);
}
