/* io/spool: records back in order after a reopen, cursors per reader, a torn tail cut at open,
 * a flipped byte caught by the CRC, the lowest class dropped first when full, segments deleted
 * once every reader passed them. */
#include <errno.h>
#include <fcntl.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#include <cmocka.h>

#include "gw_test_tmp.h"
#include "io/spool.h"

static char err[GW_ERR_MAX];
static const char *const two[] = { "mqtt", "postgres" };

static struct gw_spool *open_spool(const char *dir, uint64_t max)
{
	struct gw_spool *sp = NULL;
	const int rc = gw_spool_open(dir, max, two, 2, &sp, err);

	if (rc)
		print_error("%s\n", err);
	assert_int_equal(rc, 0);
	return sp;
}

static void put(struct gw_spool *sp, unsigned cls, int i, size_t len)
{
	char buf[4096];
	uint64_t id;

	assert_true(len <= sizeof buf && len >= 8);
	memset(buf, 'a' + (i % 26), len);
	snprintf(buf, 8, "%07d", i);
	assert_int_equal(gw_spool_append(sp, cls, buf, len, &id, err), 0);
}

/* The number written by put, or -1 when there is no next record. */
static int next(struct gw_spool *sp, size_t reader, uint64_t *id)
{
	char buf[4096];
	struct gw_spool_rec r;
	const int rc = gw_spool_next(sp, reader, &r, buf, sizeof buf, err);

	assert_true(rc >= 0);
	if (rc == 0)
		return -1;
	if (id)
		*id = r.id;
	buf[7] = '\0';
	return atoi(buf);
}

static void test_crc32(void **state)
{
	(void)state;
	/* the check value of CRC-32/ISO-HDLC (zlib's crc32) */
	assert_int_equal(gw_spool_crc32(0, "123456789", 9), 0xCBF43926u);
	assert_int_equal(gw_spool_crc32(gw_spool_crc32(0, "1234", 4), "56789", 5), 0xCBF43926u);
}

static void test_order_cursor_reopen(void **state)
{
	char dir[PATH_MAX];
	struct gw_spool *sp;
	struct gw_spool_stats st;
	uint64_t id;

	(void)state;
	assert_int_equal(gw_test_tmpdir(dir, sizeof dir, "spool"), 0);
	sp = open_spool(dir, 1u << 20);
	for (int i = 0; i < 100; i++)
		put(sp, (unsigned)(i % 4), i, 100);
	for (int i = 0; i < 40; i++)
		assert_int_equal(next(sp, 0, &id), i);
	assert_int_equal(id, 40);       /* ids from 1 */
	gw_spool_commit(sp, 0, 30);     /* delivered 1..30; 31..40 read, not acknowledged */
	for (int i = 0; i < 100; i++)
		assert_int_equal(next(sp, 1, NULL), i);
	assert_int_equal(next(sp, 1, NULL), -1);
	gw_spool_commit(sp, 1, 100);
	assert_int_equal(gw_spool_flush(sp, err), 0);
	gw_spool_stats(sp, &st);
	assert_int_equal(st.pending[0], 70);
	assert_int_equal(st.pending[1], 0);
	assert_int_equal(st.records, 100);
	gw_spool_close(sp);

	/* reopened (a restart): reader 0 goes on after its cursor, reader 1 has nothing */
	sp = open_spool(dir, 1u << 20);
	assert_int_equal(next(sp, 0, &id), 30);
	assert_int_equal(id, 31);
	assert_int_equal(next(sp, 1, NULL), -1);
	put(sp, 0, 100, 100);
	assert_int_equal(next(sp, 1, &id), 100);
	assert_int_equal(id, 101);       /* never an id again */
	/* a rewind reads again what was not committed */
	assert_int_equal(next(sp, 0, NULL), 31);
	gw_spool_rewind(sp, 0);
	assert_int_equal(next(sp, 0, NULL), 30);
	gw_spool_close(sp);
}

static void test_torn_tail_and_crc(void **state)
{
	char dir[PATH_MAX], seg[PATH_MAX + 64];
	struct gw_spool *sp;
	struct gw_spool_stats st;
	struct stat s;
	int fd;

	(void)state;
	assert_int_equal(gw_test_tmpdir(dir, sizeof dir, "spool"), 0);
	sp = open_spool(dir, 1u << 20);
	for (int i = 0; i < 10; i++)
		put(sp, 3, i, 200);
	gw_spool_close(sp);
	snprintf(seg, sizeof seg, "%s/spool-0000000000000001.seg", dir);
	assert_int_equal(stat(seg, &s), 0);
	assert_int_equal(s.st_size, 10 * (24 + 200));
	/* a write cut off by a crash: half a header and a payload */
	fd = open(seg, O_WRONLY | O_APPEND);
	assert_true(fd >= 0);
	assert_int_equal(write(fd, "GWS1\x10\x00\x00\x00xx", 10), 10);
	close(fd);
	sp = open_spool(dir, 1u << 20);
	gw_spool_stats(sp, &st);
	assert_int_equal(st.records, 10);
	assert_int_equal(st.corrupt_bytes, 10);
	for (int i = 0; i < 10; i++)
		assert_int_equal(next(sp, 0, NULL), i);
	assert_int_equal(next(sp, 0, NULL), -1);
	put(sp, 3, 10, 200);             /* appended after the cut, readable */
	assert_int_equal(next(sp, 0, NULL), 10);
	gw_spool_close(sp);
	/* one byte of the 6th record's payload flipped: the CRC ends the segment there */
	fd = open(seg, O_RDWR);
	assert_true(fd >= 0);
	assert_int_equal(pwrite(fd, "Z", 1, 5 * (24 + 200) + 24 + 100), 1);
	close(fd);
	sp = open_spool(dir, 1u << 20);
	gw_spool_stats(sp, &st);
	assert_int_equal(st.records, 5);
	assert_int_equal(st.corrupt_bytes, 6 * (24 + 200));
	gw_spool_close(sp);
}

static void test_drop_policy(void **state)
{
	char dir[PATH_MAX];
	struct gw_spool *sp;
	struct gw_spool_stats st;
	int seen[4] = { 0 }, last[4] = { -1, -1, -1, -1 };
	const uint64_t max = 256u << 10;   /* the smallest: 16 segments of 64 KiB */

	(void)state;
	assert_int_equal(gw_test_tmpdir(dir, sizeof dir, "spool"), 0);
	sp = open_spool(dir, max);
	/* 400 records of 1000 bytes, class i % 4: half as much again as fits */
	for (int i = 0; i < 400; i++)
		put(sp, (unsigned)(i % 4), i, 1000 - 24);
	gw_spool_stats(sp, &st);
	assert_true(st.bytes <= max);
	/* class 0 went first, then class 1; class 3 (alarms) kept whole */
	assert_int_equal(st.dropped[3], 0);
	assert_int_equal(st.dropped[2], 0);
	/* all of class 0 but perhaps the newest, appended after the last drop */
	assert_true(st.dropped[0] >= 99);
	assert_true(st.dropped[1] > 0 && st.dropped[1] < 100);
	assert_int_equal(st.dropped[1] + st.dropped[0] + st.records, 400);
	for (int n; (n = next(sp, 0, NULL)) >= 0;) {
		assert_true(n > last[n % 4]);          /* in order within a class */
		last[n % 4] = n;
		seen[n % 4]++;
	}
	assert_int_equal(seen[3], 100);
	assert_int_equal(seen[2], 100);
	assert_int_equal(seen[0] + (int)st.dropped[0], 100);
	/* the newest of a class that lost records survive, the oldest went */
	assert_int_equal(last[1], 397);
	assert_int_equal(seen[1] + (int)st.dropped[1], 100);
	gw_spool_close(sp);
}

static void test_segments_deleted(void **state)
{
	char dir[PATH_MAX];
	struct gw_spool *sp;
	struct gw_spool_stats st;
	const uint64_t max = 256u << 10;
	uint64_t id = 0;

	(void)state;
	assert_int_equal(gw_test_tmpdir(dir, sizeof dir, "spool"), 0);
	sp = open_spool(dir, max);
	for (int i = 0; i < 200; i++)
		put(sp, 1, i, 1000 - 24);
	gw_spool_stats(sp, &st);
	assert_true(st.segments >= 3);
	while (next(sp, 0, &id) >= 0)
		;
	gw_spool_commit(sp, 0, id);
	assert_int_equal(gw_spool_flush(sp, err), 0);
	gw_spool_stats(sp, &st);
	assert_true(st.segments >= 3);   /* the other reader has not had them */
	gw_spool_commit(sp, 1, 100);
	assert_int_equal(gw_spool_flush(sp, err), 0);
	gw_spool_stats(sp, &st);
	assert_int_equal(st.pending[1], 100);
	assert_true(st.records >= 100 && st.records < 200);
	assert_int_equal(st.dropped[1], 0);
	gw_spool_close(sp);
}

static void test_bad_arguments(void **state)
{
	char dir[PATH_MAX], cur[PATH_MAX + 32];
	struct gw_spool *sp = NULL;
	const char *bad[] = { "../x" };
	FILE *f;

	(void)state;
	assert_int_equal(gw_test_tmpdir(dir, sizeof dir, "spool"), 0);
	assert_int_equal(gw_spool_open(dir, 1000, two, 2, &sp, err), -EINVAL);
	assert_int_equal(gw_spool_open(dir, 1u << 20, bad, 1, &sp, err), -EINVAL);
	snprintf(cur, sizeof cur, "%s/cursor-mqtt", dir);
	f = fopen(cur, "w");
	assert_non_null(f);
	fputs("12x\n", f);
	fclose(f);
	assert_int_equal(gw_spool_open(dir, 1u << 20, two, 2, &sp, err), -EINVAL);
	assert_non_null(strstr(err, "cursor-mqtt:1: expected the id of a record, got '12x"));
	assert_null(sp);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_crc32),
		cmocka_unit_test(test_order_cursor_reopen),
		cmocka_unit_test(test_torn_tail_and_crc),
		cmocka_unit_test(test_drop_policy),
		cmocka_unit_test(test_segments_deleted),
		cmocka_unit_test(test_bad_arguments),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
