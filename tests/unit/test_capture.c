/* Event capture: the pre-trigger ring comes out oldest first, followed by exactly post_s of
 * samples; the sidecar sits beside the WAV; the quota deletes the oldest and refuses what can
 * never fit. */
#include <errno.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sndfile.h>
#include <unistd.h>
#include <cmocka.h>

#include "capture.h"
#include "conf/config.h"
#include "gw_test_tmp.h"

#define RATE 100.0
#define CH 2

static void config(struct gw_config *cfg, const char *dir, double quota_mb)
{
	gw_config_defaults(cfg);
	snprintf(cfg->state_directory, sizeof cfg->state_directory, "%s", dir);
	cfg->capture.pre_s = 0.5;     /* 50 frames */
	cfg->capture.post_s = 0.2;    /* 20 frames */
	cfg->capture.quota_mb = quota_mb;
	cfg->n_sensors = 1;
	snprintf(cfg->sensor[0].name, sizeof cfg->sensor[0].name, "ring_a");
	cfg->sensor[0].channel = 0;
	cfg->sensor[0].sensitivity_mv_per_g = 100;
	cfg->has_tacho = true;
	cfg->tacho.channel = 1;
}

/* Frames whose channel 0 is the frame index and channel 1 its negative. */
static void push(struct gw_capture *c, size_t *next, size_t n)
{
	float buf[2 * 64];

	while (n) {
		const size_t k = n < 64 ? n : 64;

		for (size_t i = 0; i < k; i++) {
			buf[2 * i] = (float)(*next + i);
			buf[2 * i + 1] = -(float)(*next + i);
		}
		gw_capture_frames(c, buf, k);
		*next += k;
		n -= k;
	}
}

static void test_ring_order_and_post(void **state)
{
	char dir[PATH_MAX], path[4400], side[4410], err[GW_ERR_MAX];
	struct gw_config cfg;
	struct gw_capture *c = NULL;
	size_t next = 0;
	SF_INFO info = { 0 };
	float got[2 * 100];

	(void)state;
	assert_int_equal(gw_test_tmpdir(dir, sizeof dir, "capture"), 0);
	config(&cfg, dir, 10);
	assert_int_equal(gw_capture_new(&cfg, RATE, CH, &c, err), 0);
	push(c, &next, 237);                       /* the ring wraps several times */
	assert_int_equal(gw_capture_trigger(c, path, sizeof path, err), 0);
	assert_int_equal(gw_capture_trigger(c, path, sizeof path, err), -EBUSY);
	/* until closed, the capture is NAME.wav.part only, and no sidecar */
	snprintf(side, sizeof side, "%s.part", path);
	assert_int_equal(access(side, F_OK), 0);
	assert_int_equal(access(path, F_OK), -1);
	push(c, &next, 45);                        /* only 20 are post-trigger */
	assert_int_equal(access(side, F_OK), -1);  /* renamed once the 20 are in */
	assert_int_equal(access(path, F_OK), 0);
	gw_capture_free(c);

	SNDFILE *sf = sf_open(path, SFM_READ, &info);

	assert_non_null(sf);
	assert_int_equal(info.channels, CH);
	assert_int_equal(info.samplerate, 100);
	/* ring of pre_s * rate + 1 = 51 frames: 186..236, then 237..256 */
	assert_int_equal(info.frames, 51 + 20);
	assert_int_equal(sf_readf_float(sf, got, 100), 71);
	for (int i = 0; i < 71; i++) {
		assert_true(got[2 * i] == (float)(186 + i));
		assert_true(got[2 * i + 1] == -(float)(186 + i));
	}
	sf_close(sf);
	snprintf(side, sizeof side, "%.*s.json", (int)(strlen(path) - 4), path);
	assert_int_equal(access(side, R_OK), 0);
}

static void test_quota(void **state)
{
	char dir[PATH_MAX], p1[4400], p2[4400], err[GW_ERR_MAX];
	struct gw_config cfg;
	struct gw_capture *c = NULL;
	size_t next = 0;

	(void)state;
	assert_int_equal(gw_test_tmpdir(dir, sizeof dir, "capture"), 0);
	/* a capture is reckoned at 71 frames x 2 x 4 bytes + 4096 = 4664 bytes before it is
	 * written (about 1 kB on disk with its sidecar): 5 kB hold one only */
	config(&cfg, dir, 0.005);
	assert_int_equal(gw_capture_new(&cfg, RATE, CH, &c, err), 0);
	push(c, &next, 100);
	assert_int_equal(gw_capture_trigger(c, p1, sizeof p1, err), 0);
	push(c, &next, 30);
	sleep(1);                                  /* a later name */
	assert_int_equal(gw_capture_trigger(c, p2, sizeof p2, err), 0);
	push(c, &next, 30);
	assert_string_not_equal(p1, p2);
	assert_int_equal(access(p1, F_OK), -1);    /* the oldest went for the new one */
	assert_int_equal(access(p2, F_OK), 0);
	assert_int_equal(gw_capture_count(c), 2);
	gw_capture_free(c);

	config(&cfg, dir, 0.001);                  /* 1 kB: never */
	assert_int_equal(gw_capture_new(&cfg, RATE, CH, &c, err), 0);
	push(c, &next, 100);
	assert_int_equal(gw_capture_trigger(c, p1, sizeof p1, err), -EDQUOT);
	assert_non_null(strstr(err, "quota_mb"));
	gw_capture_free(c);
	assert_int_equal(gw_test_tmpdir_remove(dir), 0);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_ring_order_and_post),
		cmocka_unit_test(test_quota),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
