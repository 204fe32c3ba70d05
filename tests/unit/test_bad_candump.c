/* Bad candump -l logs through the daemon's candump source: malformed lines (each must stop
 * the replay with FILE:LINE:COLUMN and what was expected), time going backwards and jumping
 * (no hang, no lost frame), CRLF line ends, blank and comment lines, error frames, unknown
 * ids and remote requests (counted, dropped), sequence gaps (counted, the block after the gap
 * is flagged and skips the lost samples), an empty and a missing log. */
#include <errno.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>
#include <cmocka.h>

#include "gw_test_tmp.h"
#include "source.h"

static char tmpdir[PATH_MAX];
static char err[GW_ERR_MAX];
static char log_path[PATH_MAX];

static void write_log(const char *text)
{
	FILE *f = fopen(log_path, "w");

	assert_non_null(f);
	fputs(text, f);
	fclose(f);
}

static struct gw_source *open_log(bool realtime)
{
	struct gw_source *s = malloc(sizeof *s);
	struct gw_config cfg;

	assert_non_null(s);
	gw_config_defaults(&cfg);
	snprintf(cfg.path, sizeof cfg.path, "test.conf");
	cfg.source.type = GW_SOURCE_CANDUMP;
	snprintf(cfg.source.path, sizeof cfg.source.path, "%s", log_path);
	cfg.source.realtime = realtime;
	cfg.source.channels = 2;
	cfg.source.block_frames = 64;
	gw_source_init(s, &cfg);
	assert_ptr_equal(s->ops, &gw_source_candump_ops);
	assert_int_equal(s->ops->open(s, err), 0);
	return s;
}

struct result {
	int last;                 /* the final read's result */
	uint64_t frames, blocks, gaps;
	uint64_t first_after_gap; /* first_frame of the first flagged block */
	float first_sample;
};

static struct result drain(struct gw_source *s)
{
	float buf[64 * 2];
	struct result res = { 0 };
	int r;

	for (int guard = 0; guard < 100000; guard++) {
		struct gw_block blk = { .capacity = 64, .channels = 2, .data = buf };

		r = s->ops->read(s, &blk);
		if (blk.n_frames) {
			if (res.blocks == 0)
				res.first_sample = buf[0];
			if (blk.gap_before && !res.gaps++)
				res.first_after_gap = blk.first_frame;
			res.frames += blk.n_frames;
			res.blocks++;
		}
		if (r != 1)
			break;
	}
	res.last = r;
	return res;
}

/* "(T) can0 100#SS0100FFFF": accel frame, seq SS, one sample frame: ch0 = 1, ch1 = -1 */
static void accel_lines(char *out, size_t size, double t0, double dt, int seq0, int n)
{
	size_t used = 0;

	for (int i = 0; i < n; i++)
		used += (size_t)snprintf(out + used, size - used, "(%.6f) can0 100#%02X0100FFFF\n",
					 t0 + i * dt, (seq0 + i) & 255);
}

static void test_malformed_lines(void **state)
{
	static const struct {
		const char *line;
		int col;              /* 1-based column the message must point at */
		const char *what;
	} bad[] = {
		{ "1436509052.249713 can0 100#00", 1, "'(' opening the timestamp" },
		{ "(x) can0 100#00", 2, "a timestamp in seconds" },
		{ "(-1.0) can0 100#00", 2, "a timestamp in seconds" },
		{ "(1.0 can0 100#00", 5, "')' closing the timestamp" },
		{ "(1.0)can0 100#00", 6, "a blank before the interface name" },
		{ "(1.0)  100#00", 7, "an interface name of 1-31 characters" },
		{ "(1.0) can0	100#00", 11, "a blank before the frame" },
		{ "(1.0) can0 12#00", 12, "3 (standard) or 8 (extended) hex digits of CAN id" },
		{ "(1.0) can0 123456789#00", 20, "at most 8 hex digits of CAN id" },
		{ "(1.0) can0 800#00", 12, "a standard CAN id up to 7FF" },
		{ "(1.0) can0 100 00", 15, "'#' after the CAN id" },
		{ "(1.0) can0 100#0", 17, "data as pairs of hex digits" },
		{ "(1.0) can0 100#001122334455667788", 32, "at most 8 data bytes" },
		{ "(1.0) can0 100##X00", 17, "one hex digit of CAN FD flags after '##'" },
		{ "(1.0) can0 100##0112233445566778899", 36, "a CAN FD length (0-8, 12, 16, 20, 24, 32, 48 or 64 bytes)" },
		{ "(1.0) can0 100#R9", 17, "a remote request length 0-8" },
		{ "(1.0) can0 100#0011_9", 20, "'_' and a len8_dlc 9-F only after 8 data bytes" },
		{ "(1.0) can0 100#0011 extra", 21, "the end of the line after the frame" },
	};

	(void)state;
	for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
		char text[512], want[PATH_MAX + 512];
		struct gw_source *s;
		struct result res;

		snprintf(text, sizeof text, "(1.0) can0 100#000100FFFF\n\n%s\n(2.0) can0 100#010100FFFF\n",
			 bad[i].line);
		write_log(text);
		s = open_log(false);
		res = drain(s);
		snprintf(want, sizeof want, "%s:3:%d: expected %s", log_path, bad[i].col, bad[i].what);
		if (res.last != -EBADMSG || strcmp(s->err, want) != 0)
			fail_msg("line '%s': result %d, message '%s', expected '%s'", bad[i].line,
				 res.last, s->err, want);
		assert_int_equal(s->stats.bad_lines, 1);
		s->ops->close(s);
		free(s);
	}
}

static void test_time_backwards_and_jumps(void **state)
{
	char text[8192];
	size_t used;
	struct timespec a, b;

	(void)state;
	/* 40 frames 1 ms apart, then time goes back 1000 s, then a 1e-3 s step again: realtime
	 * pacing must not wait for the past (nor for the next 1000 s) */
	accel_lines(text, sizeof text, 2000.0, 0.001, 0, 20);
	used = strlen(text);
	accel_lines(text + used, sizeof text - used, 1000.0, 0.001, 20, 20);
	write_log(text);
	struct gw_source *s = open_log(true);

	clock_gettime(CLOCK_MONOTONIC, &a);
	struct result res = drain(s);

	clock_gettime(CLOCK_MONOTONIC, &b);
	assert_int_equal(res.last, -ENODATA);
	assert_int_equal(res.frames, 40);
	assert_int_equal(res.gaps, 0);
	assert_float_equal(res.first_sample, 10.0 / 32768, 1e-9);
	/* 19 ms of log before the step back: well under a second even on a loaded machine */
	assert_true((double)(b.tv_sec - a.tv_sec) + (b.tv_nsec - a.tv_nsec) * 1e-9 < 1.0);
	s->ops->close(s);
	free(s);
}

static void test_counted_drops(void **state)
{
	char text[16384];
	size_t used;

	(void)state;
	accel_lines(text, sizeof text, 1.0, 0.001, 0, 10);
	used = strlen(text);
	used += (size_t)snprintf(text + used, sizeof text - used,
		"# a comment line\n"
		"\n"
		"(1.010000) can0 20000004#0004000000000000\r\n"  /* error frame: controller problem */
		"(1.010100) can0 20000040#0000000000000000\n"    /* error frame: bus-off */
		"(1.010200) can0 123#1122\n"                     /* unknown id */
		"(1.010300) can0 100#R\n"                        /* remote request for the accel id */
		"(1.010400) can0 100#05\n"                       /* too short for a sample frame */
		"   (1.010500) can0 100#0A0100FFFF R\n");         /* seq 10: in sequence, indented */
	/* seq 11..14 lost, 15.. arrive */
	accel_lines(text + used, sizeof text - used, 1.02, 0.001, 15, 10);
	write_log(text);
	struct gw_source *s = open_log(false);
	struct result res = drain(s);

	assert_int_equal(res.last, -ENODATA);
	assert_int_equal(res.frames, 21);
	assert_int_equal(res.gaps, 1);
	/* 11 frames of one sample before the gap, 4 lost: the next block starts at frame 15 */
	assert_int_equal(res.first_after_gap, 15);
	assert_int_equal(s->stats.can.error_frames, 2);
	assert_int_equal(s->stats.can.bus_off, 1);
	assert_int_equal(s->stats.can.unknown_ids, 1);
	assert_int_equal(s->stats.can.remote, 1);
	assert_int_equal(s->stats.can.malformed, 1);
	assert_int_equal(s->stats.can.lost_frames, 4);
	assert_int_equal(s->stats.can.lost_samples, 4);
	assert_int_equal(s->stats.can.accel_frames, 21);
	assert_int_equal(s->stats.bad_lines, 0);
	s->ops->close(s);
	free(s);
}

static void test_empty_missing_overlong(void **state)
{
	struct gw_source *s;
	struct result res;
	char *text;

	(void)state;
	write_log("");
	s = open_log(false);
	res = drain(s);
	assert_int_equal(res.last, -ENODATA);
	assert_int_equal(res.frames, 0);
	s->ops->close(s);
	free(s);
	/* a 1 MB line: refused with its column, read in one piece */
	text = malloc(1 << 20);
	assert_non_null(text);
	memcpy(text, "(1.0) can0 100#00", 17);
	memset(text + 17, '1', (1 << 20) - 19);
	text[(1 << 20) - 2] = '\n';
	text[(1 << 20) - 1] = '\0';
	write_log(text);
	free(text);
	s = open_log(false);
	res = drain(s);
	assert_int_equal(res.last, -EBADMSG);
	assert_non_null(strstr(s->err, ":1:32: expected at most 8 data bytes"));
	s->ops->close(s);
	free(s);
	/* missing */
	unlink(log_path);
	s = malloc(sizeof *s);
	assert_non_null(s);
	{
		struct gw_config cfg;

		gw_config_defaults(&cfg);
		cfg.source.type = GW_SOURCE_CANDUMP;
		snprintf(cfg.source.path, sizeof cfg.source.path, "%s", log_path);
		gw_source_init(s, &cfg);
	}
	assert_int_equal(s->ops->open(s, err), -ENOENT);
	assert_non_null(strstr(err, "log.txt: cannot open: no such file"));
	free(s);
}

static int setup(void **state)
{
	(void)state;
	if (gw_test_tmpdir(tmpdir, sizeof tmpdir, "bad-candump") < 0)
		return -1;
	gw_test_path(tmpdir, "log.txt", log_path, sizeof log_path);
	return 0;
}

static int teardown(void **state)
{
	(void)state;
	return gw_test_tmpdir_remove(tmpdir);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_malformed_lines),
		cmocka_unit_test(test_time_backwards_and_jumps),
		cmocka_unit_test(test_counted_drops),
		cmocka_unit_test(test_empty_missing_overlong),
	};

	return cmocka_run_group_tests(tests, setup, teardown);
}
