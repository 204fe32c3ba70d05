/* The history database: rollups and trends against hand-computed buckets, retention moving
 * raw rows into the rollups, the size bound, the schema version, readers beside a writer in
 * WAL mode, generic messages (a synthetic levels message), alarms, spectra, the order map. */
#include <errno.h>
#include <math.h>
#include <setjmp.h>
#include <sqlite3.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>

#include "gw_test_tmp.h"
#include "io/history.h"

#define T0 1749999600000ll   /* 2025-06-15T15:00:00Z, a whole hour */
#define MIN 60000ll
#define HOUR 3600000ll
#define DAY 86400000ll

static char dir[PATH_MAX], path[PATH_MAX], err[GW_ERR_MAX];

static int setup(void **state)
{
	static int n;
	char name[32];

	(void)state;
	if (!dir[0] && gw_test_tmpdir(dir, sizeof dir, "history") < 0)
		return -1;
	snprintf(name, sizeof name, "h%d.sqlite", n++);
	gw_test_path(dir, name, path, sizeof path);
	return 0;
}

static struct gw_history *open_write(void)
{
	struct gw_history *h = NULL;

	assert_int_equal(gw_history_open(path, GW_HISTORY_WRITE, &h, err), 0);
	return h;
}

static struct gw_history *open_read(void)
{
	struct gw_history *h = NULL;
	int r = gw_history_open(path, GW_HISTORY_READ, &h, err);

	if (r)
		fprintf(stderr, "%s\n", err);
	assert_int_equal(r, 0);
	return h;
}

static void put(struct gw_history *h, const char *name, int64_t t, double v)
{
	assert_int_equal(gw_history_add_point(h, "rig1", "features", name, "m/s^2", t, v, err), 0);
}

static void test_trend_buckets(void **state)
{
	struct gw_history *h = open_write();
	struct gw_history_point p[8];
	size_t n;

	(void)state;
	assert_int_equal(gw_history_begin(h, err), 0);
	/* minute 0: 1 2 3 4 at 0, 10, 20, 30 s; minute 1: 10 at 0 s, -2 at 50 s; minute 3: 7 */
	put(h, "ring_a.rms", T0, 1);
	put(h, "ring_a.rms", T0 + 10000, 2);
	put(h, "ring_a.rms", T0 + 20000, 3);
	put(h, "ring_a.rms", T0 + 30000, 4);
	put(h, "ring_a.rms", T0 + MIN, 10);
	put(h, "ring_a.rms", T0 + MIN + 50000, -2);
	put(h, "ring_a.rms", T0 + 3 * MIN, 7);
	put(h, "ring_a.rms", T0 + 3 * MIN, 99);  /* the same time again: ignored */
	assert_int_equal(gw_history_commit(h, err), 0);

	/* raw: 20 s buckets over the first minute */
	assert_int_equal(gw_history_trend(h, "rig1", "ring_a.rms", T0, T0 + MIN, 3, p, &n, err), 0);
	assert_int_equal(n, 2);
	assert_int_equal(p[0].t_ms, T0);
	assert_true(p[0].min == 1 && p[0].max == 2 && p[0].mean == 1.5 && p[0].n == 2);
	assert_int_equal(p[1].t_ms, T0 + 20000);
	assert_true(p[1].min == 3 && p[1].max == 4 && p[1].mean == 3.5 && p[1].n == 2);

	/* per-minute rollups: 2-minute buckets over 4 minutes */
	assert_int_equal(gw_history_trend(h, NULL, "ring_a.rms", T0, T0 + 4 * MIN, 2, p, &n, err), 0);
	assert_int_equal(n, 2);
	assert_true(p[0].t_ms == T0 && p[0].min == -2 && p[0].max == 10 && p[0].n == 6);
	assert_true(fabs(p[0].mean - 18.0 / 6) < 1e-12);
	assert_true(p[1].t_ms == T0 + 2 * MIN && p[1].min == 7 && p[1].max == 7 && p[1].n == 1);

	/* per-hour: one bucket of a day */
	assert_int_equal(gw_history_trend(h, "rig1", "ring_a.rms", T0 - (T0 % HOUR), T0 + DAY, 24,
					  p, &n, err), 0);
	assert_int_equal(n, 1);
	assert_true(p[0].min == -2 && p[0].max == 10 && p[0].n == 7 && fabs(p[0].mean - 25.0 / 7) < 1e-12);

	assert_int_equal(gw_history_trend(h, "rig1", "nosuch", T0, T0 + 1, 1, p, &n, err), -ENOENT);
	assert_non_null(strstr(err, "no series 'nosuch'"));
	assert_int_equal(gw_history_trend(h, "rig1", "ring_a.rms", T0, T0, 1, p, &n, err), -EINVAL);
	assert_int_equal(gw_history_trend(h, "rig1", "ring_a.rms", T0, T0 + 1, 0, p, &n, err), -EINVAL);
	gw_history_close(h);
}

static int count_series(const struct gw_history_series_info *s, void *user)
{
	struct gw_history_series_info *out = user;

	if (strcmp(s->name, "ring_a.rms") == 0)
		*out = *s;
	return 0;
}

static void test_retention_downsamples(void **state)
{
	struct gw_history *h = open_write();
	struct gw_history_retention ret;
	struct gw_history_retain_stats st = { 0 };
	struct gw_history_series_info si = { 0 };
	struct gw_history_point p[4];
	size_t n;

	(void)state;
	/* 10 days, one value a minute: day d, minute m -> d * 1000 + m % 60 */
	assert_int_equal(gw_history_begin(h, err), 0);
	for (int64_t d = 0; d < 10; d++)
		for (int64_t m = 0; m < 1440; m++)
			put(h, "ring_a.rms", T0 + d * DAY + m * MIN, (double)(d * 1000 + m % 60));
	assert_int_equal(gw_history_commit(h, err), 0);
	gw_history_retention_default(&ret);
	assert_int_equal(gw_history_retain(h, &ret, 0, &st, err), 0);
	/* the newest point is at day 9 + 1439 min: raw older than 7 days before it goes */
	const int64_t newest = T0 + 9 * DAY + 1439 * MIN, cut = newest - 7 * DAY;
	const uint64_t gone = (uint64_t)((cut - T0 + MIN - 1) / MIN);

	assert_int_equal(st.points, gone);
	assert_int_equal(st.minutes, 0);
	assert_int_equal(gw_history_series(h, "rig1", count_series, &si, err), 0);
	assert_int_equal(si.count, 14400 - gone);
	assert_int_equal(si.first_ms, T0 - (T0 % HOUR));      /* the first hour's rollup */
	assert_int_equal(si.last_ms, newest);

	/* day 0, hour 2 (minutes 120-179): from the rollups now, values 0..59 */
	const int64_t a = T0 + 2 * HOUR;

	assert_int_equal(gw_history_trend(h, "rig1", "ring_a.rms", a, a + HOUR, 1, p, &n, err), 0);
	assert_int_equal(n, 1);
	assert_true(p[0].min == 0 && p[0].max == 59 && p[0].n == 60 && p[0].mean == 29.5);
	/* a 1-second bucket width asks for raw rows, which are gone: the minute rollups answer */
	assert_int_equal(gw_history_trend(h, "rig1", "ring_a.rms", a, a + 2 * MIN, 120, p, &n, err), 0);
	assert_int_equal(n, 2);
	assert_true(p[0].t_ms == a && p[0].min == 0 && p[0].n == 1);
	assert_true(p[1].t_ms == a + MIN && p[1].min == 1 && p[1].n == 1);
	/* day 9, still raw: the same question answers from the raw rows */
	const int64_t b = T0 + 9 * DAY + 2 * HOUR;

	assert_int_equal(gw_history_trend(h, "rig1", "ring_a.rms", b, b + HOUR, 1, p, &n, err), 0);
	assert_true(p[0].min == 9000 && p[0].max == 9059 && p[0].n == 60);

	/* minute rollups past their age go too; the hour ones stay */
	ret.minute_ms = 2 * DAY;
	memset(&st, 0, sizeof st);
	assert_int_equal(gw_history_retain(h, &ret, 0, &st, err), 0);
	assert_true(st.minutes > 0);
	assert_int_equal(gw_history_trend(h, "rig1", "ring_a.rms", a, a + 2 * MIN, 120, p, &n, err), 0);
	assert_int_equal(n, 1);                              /* the hour's row, in bucket 0 */
	assert_true(p[0].min == 0 && p[0].max == 59 && p[0].n == 60);
	gw_history_close(h);
}

static void test_size_bound(void **state)
{
	struct gw_history *h = open_write();
	struct gw_history_retention ret = { 0 };
	struct gw_history_retain_stats st = { 0 };
	struct gw_history_spectrum sp;
	struct gw_history_point p[2];
	size_t n;
	static float amp[4096];

	(void)state;
	for (size_t i = 0; i < 4096; i++)
		amp[i] = (float)i;
	/* 200 spectra of 16 KiB an hour apart (3.2 MB) and a value with each */
	assert_int_equal(gw_history_begin(h, err), 0);
	for (int64_t i = 0; i < 200; i++) {
		amp[0] = (float)i;
		assert_int_equal(gw_history_add_spectrum(h, "rig1", "ring_a", T0 + i * HOUR, (uint64_t)i,
							 890, 1.0 / 48, 4096, amp, err), 0);
		put(h, "ring_a.rms", T0 + i * HOUR, (double)i);
	}
	assert_int_equal(gw_history_commit(h, err), 0);
	assert_true(gw_history_used_bytes(h) > 3000000);
	ret.max_bytes = 1000000;
	assert_int_equal(gw_history_retain(h, &ret, 0, &st, err), 0);
	assert_true(gw_history_used_bytes(h) <= 1000000);
	assert_false(st.over_size);
	assert_true(st.size_spectra > 100 && st.size_spectra < 200);
	assert_int_equal(st.size_points, st.size_spectra);   /* the same hours went */
	/* the newest stayed, the oldest went */
	assert_int_equal(gw_history_spectrum(h, "rig1", NULL, INT64_MAX, &sp, err), 0);
	assert_int_equal(sp.t_ms, T0 + 199 * HOUR);
	assert_int_equal(gw_history_spectrum(h, "rig1", "ring_a", T0, &sp, err), 0);
	assert_int_equal(sp.block, st.size_spectra);
	assert_true(sp.amp[0] == (float)st.size_spectra && sp.amp[4095] == 4095.0f);
	/* the rollups of what went are still there */
	assert_int_equal(gw_history_trend(h, "rig1", "ring_a.rms", T0, T0 + 200 * HOUR, 1, p, &n, err), 0);
	assert_true(p[0].n == 200 && p[0].min == 0 && p[0].max == 199);
	/* a bound below what the rollups need: every raw row goes, and it says so */
	ret.max_bytes = 4096;
	memset(&st, 0, sizeof st);
	assert_int_equal(gw_history_retain(h, &ret, 0, &st, err), 0);
	assert_true(st.over_size);
	assert_int_equal(gw_history_spectrum(h, "rig1", NULL, INT64_MAX, &sp, err), -ENOENT);
	assert_int_equal(gw_history_check(h, err), 0);
	gw_history_close(h);
	/* the file shrank with the pages it gave back */
	struct gw_history *r = open_read();

	assert_true(gw_history_file_bytes(r) < 1000000);
	gw_history_close(r);
}

static int count_spectra(const char *machine, const char *sensor, uint64_t count,
			 int64_t first_ms, int64_t last_ms, void *user)
{
	(void)machine;
	(void)first_ms;
	(void)last_ms;
	if (strcmp(sensor, "ring_a") == 0)
		*(uint64_t *)user = count;
	return 0;
}

/* Spectra every 16 s for 3 h, an alarm in the first hour: after retention with every
 * spectrum kept for 1 h and one per 10 min before, the last hour's 226 stay, the first two
 * hours keep 12 (the first of each 10 min) and the one at the alarm; a second pass keeps the
 * same. */
static void test_spectra_thinned(void **state)
{
	struct gw_history *h = open_write();
	struct gw_history_retention ret = { 0 };
	struct gw_history_retain_stats st = { 0 };
	struct gw_history_spectrum sp;
	const int64_t step = 16000, alarm_t = T0 + 139 * step; /* 37 min 4 s: not a span's first */
	const float amp[8] = { 1, 2, 3, 4, 5, 6, 7, 8 };
	uint64_t n = 0;
	int64_t last = 0;
	size_t pts;

	(void)state;
	assert_int_equal(gw_history_begin(h, err), 0);
	for (int64_t t = T0; t < T0 + 3 * HOUR; t += step) {
		assert_int_equal(gw_history_add_spectrum(h, "rig1", "ring_a", t, (uint64_t)(t - T0) / step,
							 890, 1.0 / 48, 8, amp, err), 0);
		last = t;
	}
	json_t *al = json_pack("{s:s,s:s,s:b,s:i}", "machine", "rig1", "state", "danger", "change", 1,
			       "seq", 0);

	assert_int_equal(gw_history_add_message(h, "alarm", al, NULL, alarm_t, &pts, err), 0);
	json_decref(al);
	assert_int_equal(gw_history_commit(h, err), 0);
	ret.spectra_all_ms = HOUR;
	ret.spectra_every_ms = 10 * MIN;
	for (int pass = 0; pass < 2; pass++) {
		assert_int_equal(gw_history_retain(h, &ret, 0, &st, err), 0);
		assert_int_equal(gw_history_spectra_list(h, "rig1", count_spectra, &n, err), 0);
		/* the last hour before the newest (last - 1 h, last]: 225 spectra */
		const uint64_t recent = (uint64_t)((last - (last - HOUR)) / step) + 1;

		assert_int_equal(n, recent + 12 + 1);
	}
	/* the alarm's spectrum is there, its neighbour is not */
	assert_int_equal(gw_history_spectrum(h, "rig1", "ring_a", alarm_t, &sp, err), 0);
	assert_int_equal(sp.t_ms, alarm_t);
	assert_int_equal(gw_history_spectrum(h, "rig1", "ring_a", alarm_t + step, &sp, err), 0);
	assert_true(sp.t_ms != alarm_t + step);
	assert_int_equal(gw_history_check(h, err), 0);
	gw_history_close(h);
}

static void test_schema_version(void **state)
{
	struct gw_history *h = open_write();
	sqlite3 *db;

	(void)state;
	gw_history_close(h);
	assert_int_equal(sqlite3_open(path, &db), SQLITE_OK);
	assert_int_equal(sqlite3_exec(db, "UPDATE meta SET value = '2' WHERE key = 'schema_version'",
				      NULL, NULL, NULL), SQLITE_OK);
	sqlite3_close(db);
	assert_int_equal(gw_history_open(path, GW_HISTORY_READ, &h, err), -EPROTONOSUPPORT);
	assert_null(h);
	assert_non_null(strstr(err, "history schema version 2; this gearwatch reads version 1"));
	assert_int_equal(gw_history_open(path, GW_HISTORY_WRITE, &h, err), -EPROTONOSUPPORT);
	assert_non_null(strstr(err, "writes version 1"));

	/* an SQLite file of someone else's, a file that is no database, a missing one */
	char other[PATH_MAX];

	gw_test_path(dir, "other.sqlite", other, sizeof other);
	assert_int_equal(sqlite3_open(other, &db), SQLITE_OK);
	assert_int_equal(sqlite3_exec(db, "CREATE TABLE x(a)", NULL, NULL, NULL), SQLITE_OK);
	sqlite3_close(db);
	assert_int_equal(gw_history_open(other, GW_HISTORY_READ, &h, err), -EINVAL);
	assert_non_null(strstr(err, "not a gearwatch history"));
	assert_int_equal(gw_history_open(other, GW_HISTORY_WRITE, &h, err), -EINVAL);
	gw_test_path(dir, "text.sqlite", other, sizeof other);
	FILE *f = fopen(other, "w");

	assert_non_null(f);
	fputs("this is not a database, but it is long enough to be mistaken for a header.\n", f);
	fclose(f);
	assert_true(gw_history_open(other, GW_HISTORY_READ, &h, err) < 0);
	assert_non_null(strstr(err, other));
	gw_test_path(dir, "nosuch.sqlite", other, sizeof other);
	assert_int_equal(gw_history_open(other, GW_HISTORY_READ, &h, err), -ENOENT);
	assert_non_null(strstr(err, "expected the history database"));
}

static void test_read_while_writing(void **state)
{
	struct gw_history *w = open_write(), *r;
	struct gw_history_point p[2];
	size_t n;

	(void)state;
	assert_int_equal(gw_history_begin(w, err), 0);
	put(w, "ring_a.rms", T0, 1);
	assert_int_equal(gw_history_commit(w, err), 0);
	r = open_read();
	/* a batch in progress: the reader sees what was committed, and is not blocked */
	assert_int_equal(gw_history_begin(w, err), 0);
	put(w, "ring_a.rms", T0 + 1000, 5);
	assert_int_equal(gw_history_trend(r, "rig1", "ring_a.rms", T0, T0 + MIN, 1, p, &n, err), 0);
	assert_true(n == 1 && p[0].n == 1 && p[0].max == 1);
	assert_int_equal(gw_history_commit(w, err), 0);
	assert_int_equal(gw_history_trend(r, "rig1", "ring_a.rms", T0, T0 + MIN, 1, p, &n, err), 0);
	assert_true(n == 1 && p[0].n == 2 && p[0].max == 5);
	/* a reader cannot write */
	assert_int_equal(gw_history_begin(r, err), -EROFS);
	/* a failed batch leaves nothing: a series made in it and its point are gone */
	assert_int_equal(gw_history_begin(w, err), 0);
	put(w, "ring_b.rms", T0, 3);
	gw_history_rollback(w);
	assert_int_equal(gw_history_trend(r, "rig1", "ring_b.rms", T0, T0 + MIN, 1, p, &n, err), -ENOENT);
	assert_int_equal(gw_history_begin(w, err), 0);
	put(w, "ring_b.rms", T0, 4);
	assert_int_equal(gw_history_commit(w, err), 0);
	assert_int_equal(gw_history_trend(r, "rig1", "ring_b.rms", T0, T0 + MIN, 1, p, &n, err), 0);
	assert_true(n == 1 && p[0].max == 4);
	gw_history_close(r);
	gw_history_close(w);
}

struct seen {
	int n;
	char text[8][512];
};

static int keep_json(const json_t *m, void *user)
{
	struct seen *s = user;
	char *t = json_dumps(m, JSON_COMPACT | JSON_SORT_KEYS);

	snprintf(s->text[s->n++], sizeof s->text[0], "%s", t);
	free(t);
	return s->n == 8;
}

static int find_levels(const struct gw_history_series_info *s, void *user)
{
	struct seen *out = user;

	snprintf(out->text[out->n++], sizeof out->text[0], "%s %s %s %s %lld %lld %llu", s->machine,
		 s->kind, s->name, s->unit, (long long)(s->first_ms - T0), (long long)(s->last_ms - T0),
		 (unsigned long long)s->count);
	return 0;
}

static void test_messages(void **state)
{
	struct gw_history *h = open_write();
	struct seen seen = { 0 };
	struct gw_history_point p[1];
	size_t n, pts;

	(void)state;
	/* a levels message as the levels topic will publish it (header included) */
#define LEVELS "{\"schema\":1,\"topic\":\"levels.rig1\",\"machine\":\"rig1\",\"seq\":%d," \
			 "\"stream_time_s\":%d,\"interval_s\":1,\"rpm\":890.5,\"operating_state\":\"running\"," \
			 "\"levels\":{\"ring_a.rms\":%g,\"ring_a.crest\":3.5,\"ring_a.velocity_rms\":1.25," \
			 "\"ring_b.rms\":null,\"bad\":\"x\"}}"
	json_t *units = json_pack("{s:s,s:s}", "ring_a.rms", "m/s^2", "ring_a.velocity_rms", "mm/s");

	assert_int_equal(gw_history_begin(h, err), 0);
	for (int i = 0; i < 3; i++) {
		char text[600];
		json_error_t je;

		snprintf(text, sizeof text, LEVELS, i, i, 2.0 * i);
		json_t *m = json_loads(text, 0, &je);

		assert_non_null(m);
		assert_int_equal(gw_history_add_message(h, "levels", m, units, T0 + i * 1000, &pts, err), 0);
		assert_int_equal(pts, 3);
		json_decref(m);
	}
	json_t *al = json_pack("{s:s,s:s,s:b,s:i}", "machine", "rig1", "state", "alert", "change", 1, "seq", 0);

	assert_int_equal(gw_history_add_message(h, "alarm", al, NULL, T0 + 500, &pts, err), 0);
	json_object_set_new(al, "state", json_string("danger"));
	json_object_set_new(al, "seq", json_integer(1));
	assert_int_equal(gw_history_add_message(h, "alarm", al, NULL, T0 + 2500, &pts, err), 0);
	json_object_set_new(al, "machine", json_string("rig2"));
	assert_int_equal(gw_history_add_message(h, "alarm", al, NULL, T0 + 900, &pts, err), 0);
	json_object_del(al, "machine");
	assert_int_equal(gw_history_add_message(h, "alarm", al, NULL, T0, &pts, err), -EINVAL);
	json_decref(al);
	assert_int_equal(gw_history_commit(h, err), 0);
	json_decref(units);

	assert_int_equal(gw_history_series(h, NULL, find_levels, &seen, err), 0);
	assert_int_equal(seen.n, 3);
	assert_string_equal(seen.text[0], "rig1 levels levels.ring_a.crest  0 2000 3");
	assert_string_equal(seen.text[1], "rig1 levels levels.ring_a.rms m/s^2 0 2000 3");
	assert_string_equal(seen.text[2], "rig1 levels levels.ring_a.velocity_rms mm/s 0 2000 3");
	assert_int_equal(gw_history_trend(h, "rig1", "levels.ring_a.rms", T0, T0 + 3000, 1, p, &n, err), 0);
	assert_true(n == 1 && p[0].min == 0 && p[0].max == 4 && p[0].mean == 2 && p[0].n == 3);

	memset(&seen, 0, sizeof seen);
	assert_int_equal(gw_history_latest(h, "rig1", "levels", keep_json, &seen, err), 0);
	assert_int_equal(seen.n, 1);
	assert_non_null(strstr(seen.text[0], "\"seq\":2,"));
	assert_non_null(strstr(seen.text[0], "\"time_ms\":1749999602000"));
	/* alarms newest first, by machine, limited, in a range */
	memset(&seen, 0, sizeof seen);
	assert_int_equal(gw_history_alarms(h, NULL, T0, T0 + 3000, 10, keep_json, &seen, err), 0);
	assert_int_equal(seen.n, 3);
	assert_non_null(strstr(seen.text[0], "\"state\":\"danger\""));
	assert_non_null(strstr(seen.text[0], "\"time_ms\":1749999602500"));
	assert_non_null(strstr(seen.text[1], "\"machine\":\"rig2\""));
	assert_non_null(strstr(seen.text[2], "\"state\":\"alert\""));
	memset(&seen, 0, sizeof seen);
	assert_int_equal(gw_history_alarms(h, "rig1", T0, T0 + 3000, 1, keep_json, &seen, err), 0);
	assert_int_equal(seen.n, 1);
	assert_non_null(strstr(seen.text[0], "danger"));
	memset(&seen, 0, sizeof seen);
	assert_int_equal(gw_history_alarms(h, "rig1", T0 + 1000, T0 + 2500, 10, keep_json, &seen, err), 0);
	assert_int_equal(seen.n, 0);
	memset(&seen, 0, sizeof seen);
	assert_int_equal(gw_history_latest(h, NULL, "alarm", keep_json, &seen, err), 0);
	assert_int_equal(seen.n, 2);
	assert_non_null(strstr(seen.text[0], "rig1"));
	assert_non_null(strstr(seen.text[1], "rig2"));
	gw_history_close(h);
}

static void test_spectrum_nearest(void **state)
{
	struct gw_history *h = open_write();
	struct gw_history_spectrum s;
	float a[3] = { 1, 2, 3 }, b[2] = { 5, 6 };

	(void)state;
	assert_int_equal(gw_history_begin(h, err), 0);
	assert_int_equal(gw_history_add_spectrum(h, "rig1", "ring_a", T0, 1, 890, 0.5, 3, a, err), 0);
	assert_int_equal(gw_history_add_spectrum(h, "rig1", "ring_b", T0, 1, 890, 0.5, 2, b, err), 0);
	assert_int_equal(gw_history_add_spectrum(h, "rig1", "ring_a", T0 + 10000, 2, 900, 0.5, 2, b, err), 0);
	assert_int_equal(gw_history_add_spectrum(h, "rig1", "ring_a", T0, 1, 890, 0, 3, a, err), -EINVAL);
	assert_int_equal(gw_history_commit(h, err), 0);
	assert_int_equal(gw_history_spectrum(h, "rig1", NULL, T0 + 4000, &s, err), 0);
	assert_true(s.t_ms == T0 && s.block == 1 && s.n == 3 && s.amp[2] == 3 && s.rpm == 890);
	assert_string_equal(s.sensor, "ring_a");
	assert_int_equal(gw_history_spectrum(h, "rig1", "ring_a", T0 + 6000, &s, err), 0);
	assert_true(s.t_ms == T0 + 10000 && s.block == 2 && s.n == 2 && s.amp[1] == 6);
	assert_int_equal(gw_history_spectrum(h, NULL, "ring_b", INT64_MAX, &s, err), 0);
	assert_true(s.t_ms == T0 && s.amp[0] == 5 && s.order_step == 0.5);
	assert_int_equal(gw_history_spectrum(h, "rig1", "ring_c", INT64_MAX, &s, err), -ENOENT);
	assert_non_null(strstr(err, "no spectrum of machine rig1 for sensor ring_c"));
	gw_history_close(h);
}

struct rows {
	int n;
	double rpm[64];
	int64_t t[64];
};

static int keep_row(const struct gw_history_map_row *row, void *user)
{
	struct rows *r = user;

	assert_true(row->n == 2 && row->amp[1] == (float)row->rpm);
	r->rpm[r->n] = row->rpm;
	r->t[r->n++] = row->t_ms;
	return 0;
}

static void test_ordermap_sweeps(void **state)
{
	struct gw_history *h = open_write();
	struct rows rows = { 0 };
	float amp[2];
	bool kept;
	int64_t t = T0;

	(void)state;
	assert_int_equal(gw_history_begin(h, err), 0);
	/* stretch 1, a run-up 500 -> 1000 rpm in rows of 1 s; stretch 2 (after a gap) steady at
	 * 1000 rpm with a 0.5 % wobble: one row kept a minute; stretch 3 a run-down 1000 -> 800 */
	for (int i = 0; i <= 10; i++, t += 1000) {
		amp[1] = (float)(500 + 50 * i);
		assert_int_equal(gw_history_add_map_row(h, "rig1", t, t + 999, 500 + 50 * i, 0.25, 2,
							amp, &kept, err), 0);
		assert_true(kept);
	}
	const int64_t run_up_end = t - 1;

	t += 5000;
	int kept_steady = 0;

	for (int i = 0; i < 130; i++, t += 1000) {
		const double rpm = i % 2 ? 1005 : 1000;

		amp[1] = (float)rpm;
		assert_int_equal(gw_history_add_map_row(h, "rig1", t, t + 999, rpm, 0.25, 2, amp, &kept,
							err), 0);
		kept_steady += kept;
	}
	assert_int_equal(kept_steady, 3); /* the first, and one a minute */
	const int64_t steady_end = t - 1;

	t += 3000;
	for (int i = 0; i <= 4; i++, t += 1000) {
		amp[1] = (float)(1000 - 50 * i);
		assert_int_equal(gw_history_add_map_row(h, "rig1", t, t + 999, 1000 - 50 * i, 0.25, 2,
							amp, &kept, err), 0);
	}
	assert_int_equal(gw_history_commit(h, err), 0);

	/* at the end of the steady stretch the last sweep is the run-up */
	assert_int_equal(gw_history_ordermap(h, "rig1", steady_end, keep_row, &rows, err), 0);
	assert_int_equal(rows.n, 11);
	assert_true(rows.rpm[0] == 500 && rows.rpm[10] == 1000 && rows.t[10] == run_up_end);
	/* after the run-down: that one, oldest first */
	memset(&rows, 0, sizeof rows);
	assert_int_equal(gw_history_ordermap(h, NULL, INT64_MAX, keep_row, &rows, err), 0);
	assert_int_equal(rows.n, 5);
	assert_true(rows.rpm[0] == 1000 && rows.rpm[4] == 800);
	/* part way into the run-down: its rows so far (1000, 950, 900: more than 10 %) */
	memset(&rows, 0, sizeof rows);
	assert_int_equal(gw_history_ordermap(h, "rig1", steady_end + 1 + 3000 + 3999, keep_row, &rows,
					     err), 0);
	assert_int_equal(rows.n, 4);
	/* before any sweep */
	memset(&rows, 0, sizeof rows);
	assert_int_equal(gw_history_ordermap(h, "rig1", T0 + 1500, keep_row, &rows, err), -ENOENT);
	assert_non_null(strstr(err, "no speed sweep"));
	gw_history_close(h);
}

/* The rollup rows after many batches equal the rollups recomputed from the raw rows, at every
 * commit (a reader beside the writer) and to the bit at the end (the sum in the order the
 * points came): minutes and hours cut across batches, a writer reopened in the middle of a
 * minute (its rows read back from the table), a batch rolled back, a stretch sent twice. */
#define RS 3                     /* series */
#define RN 600                   /* points per series, 7 s apart: 70 minutes, 2 hours */
#define RSTEP 7000ll

struct roll_expect { int64_t t; double vmin, vmax, vsum; int64_t n; };

static double roll_value(int s, int i)
{
	/* not sums of small integers: the order of the additions shows in the bits */
	return sin(0.37 * i + s) * 3.3 + 1.0 / (i + 3) + s;
}

static void roll_put(struct gw_history *h, int s, int i)
{
	static const char *const names[RS] = { "ring_a.rms", "ring_b.rms", "ring_c.rms" };

	put(h, names[s], T0 + 13000 + i * RSTEP, roll_value(s, i));
}

/* Every rollup row of table against the raw rows grouped by step: the same rows, n, min and
 * max, and the sum within rounding. */
static void rollups_match_raw(sqlite3 *db, const char *table, int64_t step)
{
	char sql[400];
	sqlite3_stmt *st;
	int rows = 0;

	snprintf(sql, sizeof sql, "SELECT count(*) FROM %s", table);
	assert_int_equal(sqlite3_prepare_v2(db, sql, -1, &st, NULL), SQLITE_OK);
	assert_int_equal(sqlite3_step(st), SQLITE_ROW);
	const int have = sqlite3_column_int(st, 0);

	sqlite3_finalize(st);
	snprintf(sql, sizeof sql, "SELECT p.series, p.t, p.lo, p.hi, p.s, p.c, r.vmin, r.vmax, r.vsum,"
		 " r.n FROM (SELECT series, t_ms - t_ms %% %lld AS t, min(value) AS lo, max(value) AS hi,"
		 " sum(value) AS s, count(*) AS c FROM points GROUP BY series, t) p LEFT JOIN %s r"
		 " ON r.series = p.series AND r.t_ms = p.t", (long long)step, table);
	assert_int_equal(sqlite3_prepare_v2(db, sql, -1, &st, NULL), SQLITE_OK);
	while (sqlite3_step(st) == SQLITE_ROW) {
		rows++;
		assert_int_equal(sqlite3_column_type(st, 9), SQLITE_INTEGER);  /* the row is there */
		assert_int_equal(sqlite3_column_int64(st, 5), sqlite3_column_int64(st, 9));
		assert_true(sqlite3_column_double(st, 2) == sqlite3_column_double(st, 6));
		assert_true(sqlite3_column_double(st, 3) == sqlite3_column_double(st, 7));
		assert_true(fabs(sqlite3_column_double(st, 4) - sqlite3_column_double(st, 8)) <=
			    1e-12 * (double)sqlite3_column_int64(st, 5) * 10);
	}
	sqlite3_finalize(st);
	assert_int_equal(rows, have);                                 /* and no other rows */
}

static void test_rollups_equal_raw(void **state)
{
	struct gw_history *h = open_write();
	sqlite3 *db;
	int i = 0;

	(void)state;
	assert_int_equal(gw_history_begin(h, err), 0);
	roll_put(h, 0, 0);
	assert_int_equal(gw_history_commit(h, err), 0);
	assert_int_equal(sqlite3_open_v2(path, &db, SQLITE_OPEN_READONLY, NULL), SQLITE_OK);
	/* batches of 1 to 40 points per series, the writer reopened once mid-minute */
	for (int b = 0, len = 1; i < RN; b++, len = len % 40 + 7) {
		assert_int_equal(gw_history_begin(h, err), 0);
		for (int k = 0; k < len && i + k < RN; k++)
			for (int s = 0; s < RS; s++)
				if (i + k > 0 || s > 0)
					roll_put(h, s, i + k);
		if (b == 3) {
			/* lost: the next batch sends the same points again */
			gw_history_rollback(h);
			continue;
		}
		i += len;
		assert_int_equal(gw_history_commit(h, err), 0);
		rollups_match_raw(db, "minute", MIN);
		rollups_match_raw(db, "hour", HOUR);
		if (b == 6) {
			gw_history_close(h);
			h = open_write();
		}
		if (b == 9) {
			/* a stretch replayed: nothing counted twice */
			assert_int_equal(gw_history_begin(h, err), 0);
			for (int k = i - 30; k < i; k++)
				for (int s = 0; s < RS; s++)
					roll_put(h, s, k);
			assert_int_equal(gw_history_commit(h, err), 0);
		}
	}
	rollups_match_raw(db, "minute", MIN);
	rollups_match_raw(db, "hour", HOUR);

	/* to the bit: the sums in the order the points came, as an upsert per point made them */
	static const int64_t steps[2] = { MIN, HOUR };
	static const char *const tables[2] = { "minute", "hour" };

	for (int lv = 0; lv < 2; lv++) {
		struct roll_expect e[RN];
		sqlite3_stmt *st;
		char sql[160];

		for (int s = 0; s < RS; s++) {
			size_t ne = 0;

			for (int k = 0; k < RN; k++) {
				const int64_t t = T0 + 13000 + k * RSTEP, q = t - t % steps[lv];
				const double v = roll_value(s, k);

				if (!ne || e[ne - 1].t != q)
					e[ne++] = (struct roll_expect){ q, v, v, v, 1 };
				else {
					e[ne - 1].vmin = v < e[ne - 1].vmin ? v : e[ne - 1].vmin;
					e[ne - 1].vmax = v > e[ne - 1].vmax ? v : e[ne - 1].vmax;
					e[ne - 1].vsum += v;
					e[ne - 1].n++;
				}
			}
			snprintf(sql, sizeof sql, "SELECT t_ms, vmin, vmax, vsum, n FROM %s WHERE series ="
				 " %d ORDER BY t_ms", tables[lv], s + 1);
			assert_int_equal(sqlite3_prepare_v2(db, sql, -1, &st, NULL), SQLITE_OK);
			for (size_t k = 0; k < ne; k++) {
				assert_int_equal(sqlite3_step(st), SQLITE_ROW);
				assert_int_equal(sqlite3_column_int64(st, 0), e[k].t);
				assert_true(sqlite3_column_double(st, 1) == e[k].vmin);
				assert_true(sqlite3_column_double(st, 2) == e[k].vmax);
				assert_true(sqlite3_column_double(st, 3) == e[k].vsum);
				assert_int_equal(sqlite3_column_int64(st, 4), e[k].n);
			}
			assert_int_equal(sqlite3_step(st), SQLITE_DONE);
			sqlite3_finalize(st);
		}
	}
	sqlite3_close(db);
	gw_history_close(h);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test_setup(test_trend_buckets, setup),
		cmocka_unit_test_setup(test_retention_downsamples, setup),
		cmocka_unit_test_setup(test_size_bound, setup),
		cmocka_unit_test_setup(test_spectra_thinned, setup),
		cmocka_unit_test_setup(test_schema_version, setup),
		cmocka_unit_test_setup(test_read_while_writing, setup),
		cmocka_unit_test_setup(test_messages, setup),
		cmocka_unit_test_setup(test_spectrum_nearest, setup),
		cmocka_unit_test_setup(test_ordermap_sweeps, setup),
		cmocka_unit_test_setup(test_rollups_equal_raw, setup),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
