/* The history's costs, as figures (never assertions), for the shipped rig at 890 rpm with 4
 * channels at 51.2 kHz (3 accelerometers and the tacho): an analysis block of 48 carrier
 * revolutions every 16.38 s with 117 features and 3 order spectra of 12289 bins, an order-map
 * row every 4 carrier revolutions (1.37 s, 1025 bins), a levels message a second (5 levels
 * of each accelerometer), a status message a second and an alarm repeat every 10 s.
 *
 *   1. the writer: an hour of that stream through gearwatchd's history thread
 *      (daemon/history.h) as fast as it takes it, CPU seconds of the whole process (the
 *      main thread's copies included) per hour of stream, as a share of one core live;
 *   2. a year's trend of one feature: 365 days of one value a minute, raw rows past 7 days
 *      gone to the rollups as the retention does, then gw_history_trend over the year with
 *      1000 buckets (the per-hour rollups) and with 10000 (the per-minute ones), in ms;
 *   3. the database per machine-day: a day of levels and features written whole, and an
 *      hour of spectra and map rows times 24, pages in use. */
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "base/clock.h"
#include "history.h"
#include "io/history.h"

#define BLOCK_S 16.384
#define MAP_S 1.3653
#define N_FEATURES 117
#define N_BINS 12289
#define MAP_BINS 1025
#define T0 1749999600000ll

static const char *const sensors[3] = { "ring_a", "ring_b", "ring_c" };
static const char *const levels[5] = { "rms", "peak", "crest", "kurtosis", "velocity_rms" };

static double cpu_s(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
	return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static double wall_ms(void)
{
	return (double)gw_now_ns() * 1e-6;
}

static json_t *header(const char *kind, uint64_t seq, double t_s)
{
	char topic[64];

	snprintf(topic, sizeof topic, "%s.rig1", kind);
	return json_pack("{s:i,s:s,s:s,s:I,s:s,s:f}", "schema", 1, "topic", topic, "machine",
			 "rig1", "seq", (json_int_t)seq, "wall_time", "2025-06-15T15:00:00.000Z",
			 "stream_time_s", t_s);
}

static json_t *features_msg(uint64_t seq, double t_s, json_t **units)
{
	json_t *m = header("features", seq, t_s), *f = json_object();
	char name[64];

	*units = json_object();
	for (int i = 0; i < N_FEATURES; i++) {
		snprintf(name, sizeof name, "%s.feature%02d", sensors[i % 3], i / 3);
		json_object_set_new(f, name, json_real(1.0 + 0.01 * i + 1e-3 * (double)(seq % 17)));
		json_object_set_new(*units, name, json_string(i % 2 ? "m/s^2" : ""));
	}
	json_object_set_new(m, "features", f);
	json_object_set_new(m, "block", json_pack("{s:I}", "index", (json_int_t)seq));
	return m;
}

static json_t *levels_msg(uint64_t seq, double t_s, json_t **units)
{
	json_t *m = header("levels", seq, t_s), *l = json_object();
	char name[64];

	*units = json_object();
	for (int s = 0; s < 3; s++)
		for (int k = 0; k < 5; k++) {
			snprintf(name, sizeof name, "%s.%s", sensors[s], levels[k]);
			json_object_set_new(l, name, json_real(2.0 + s + 0.1 * k + 1e-3 * (double)(seq % 13)));
			json_object_set_new(*units, name, json_string(k < 2 ? "m/s^2" : k == 4 ? "mm/s" : ""));
		}
	json_object_set_new(m, "interval_s", json_real(1));
	json_object_set_new(m, "rpm", json_real(890));
	json_object_set_new(m, "operating_state", json_string("running"));
	json_object_set_new(m, "levels", l);
	return m;
}

/* seconds of the live stream through the daemon's writer; CPU seconds of it */
static double writer_cost(const char *path, double seconds, double *mb)
{
	static double amp[3][N_BINS], map_amp[MAP_BINS];
	struct gw_accel_result acc[3];
	struct gw_analysis_result r;
	struct gw_history_cfg cfg = { .enabled = true, .batch_ms = 1000 };
	struct gw_dhistory *d;
	char err[GW_ERR_MAX];
	json_t *units;

	for (int s = 0; s < 3; s++)
		for (int i = 0; i < N_BINS; i++)
			amp[s][i] = 0.01 + 1e-4 * (i % 97) + s;
	for (int i = 0; i < MAP_BINS; i++)
		map_amp[i] = 0.02 + 1e-4 * (i % 31);
	memset(acc, 0, sizeof acc);
	for (int s = 0; s < 3; s++) {
		acc[s].name = sensors[s];
		acc[s].n_order_bins = N_BINS;
		acc[s].order_amp = amp[s];
	}
	memset(&r, 0, sizeof r);
	r.n_accel = 3;
	r.accel = acc;
	r.order_step = 1.0 / 48;
	r.rpm_mean = 890;
	if (gw_dhistory_start(path, &cfg, &d, err) < 0) {
		fprintf(stderr, "%s\n", err);
		return -1;
	}
	const double c0 = cpu_s();
	double next_block = BLOCK_S, next_map = MAP_S;
	uint64_t blocks = 0, seq = 0;

	for (int s = 1; s <= (int)seconds; s++) {
		/* paced by the queue, not the clock: wait when it is deep so that nothing drops */
		json_t *st = gw_dhistory_status_json(d);

		while (json_integer_value(json_object_get(st, "queued")) > 2000) {
			json_decref(st);
			usleep(2000);
			st = gw_dhistory_status_json(d);
		}
		json_decref(st);
		json_t *m = levels_msg(seq, s, &units);

		gw_dhistory_message(d, "levels", m, units, T0 + s * 1000ll);
		json_decref(m);
		json_decref(units);
		m = header("status", seq, s);
		json_object_set_new(m, "state", json_string("running"));
		gw_dhistory_message(d, "status", m, NULL, T0 + s * 1000ll);
		json_decref(m);
		if (s % 10 == 0) {
			m = header("alarm", seq, s);
			json_object_set_new(m, "state", json_string("ok"));
			json_object_set_new(m, "change", json_false());
			gw_dhistory_message(d, "alarm", m, NULL, T0 + s * 1000ll);
			json_decref(m);
		}
		while (next_map <= s) {
			struct gw_analysis_map_row row = { .t_start_s = next_map - MAP_S, .t_end_s = next_map,
							   .rpm = 890 + 0.5 * sin(next_map),
							   .n_bins = MAP_BINS, .order_step = 0.25,
							   .amp = map_amp };

			gw_dhistory_map_row(d, "rig1", &row, T0 + (int64_t)llround(row.t_start_s * 1000),
					    T0 + (int64_t)llround(row.t_end_s * 1000));
			next_map += MAP_S;
		}
		while (next_block <= s) {
			const int64_t t = T0 + (int64_t)llround(next_block * 1000);

			m = features_msg(blocks, next_block, &units);
			gw_dhistory_message(d, "features", m, units, t);
			r.block = blocks++;
			gw_dhistory_spectra(d, "rig1", &r, t);
			json_decref(m);
			json_decref(units);
			next_block += BLOCK_S;
		}
		seq++;
	}
	json_t *st = gw_dhistory_status_json(d);

	gw_dhistory_stop(d);
	const double cpu = cpu_s() - c0;

	*mb = (double)json_integer_value(json_object_get(st, "size_bytes")) / 1048576.0;
	if (json_integer_value(json_object_get(st, "dropped")))
		printf("bench_history: (the writer dropped %lld items)\n",
		       (long long)json_integer_value(json_object_get(st, "dropped")));
	json_decref(st);
	return cpu;
}

static int year_trend(const char *path)
{
	struct gw_history *h;
	struct gw_history_retention ret;
	struct gw_history_point *p = calloc(10000, sizeof *p);
	char err[GW_ERR_MAX];
	size_t n;
	const int64_t year = 365 * 86400000ll;

	if (!p || gw_history_open(path, GW_HISTORY_WRITE, &h, err) < 0) {
		fprintf(stderr, "%s\n", err);
		free(p);
		return 1;
	}
	const double b0 = wall_ms();

	for (int64_t day = 0; day < 365; day++) {
		gw_history_begin(h, err);
		for (int64_t m = 0; m < 1440; m++)
			gw_history_add_point(h, "rig1", "features", "ring_a.rms", "m/s^2",
					     T0 + (day * 1440 + m) * 60000, 5 + sin((double)m / 100), err);
		if (gw_history_commit(h, err) < 0) {
			fprintf(stderr, "%s\n", err);
			return 1;
		}
	}
	gw_history_retention_default(&ret);
	gw_history_retain(h, &ret, 0, NULL, err);
	const double built = wall_ms() - b0;

	for (size_t points = 1000; points <= 10000; points *= 10) {
		double best = 1e9;

		for (int rep = 0; rep < 3; rep++) {
			const double t = wall_ms();

			if (gw_history_trend(h, "rig1", "ring_a.rms", T0, T0 + year, points, p, &n, err) < 0) {
				fprintf(stderr, "%s\n", err);
				return 1;
			}
			if (wall_ms() - t < best)
				best = wall_ms() - t;
		}
		printf("bench_history: trend of one feature over a year, %5zu buckets (%s rollups): "
		       "%6.1f ms (target <= 200), %zu buckets with data\n", points,
		       points == 1000 ? "per-hour" : "per-minute", best, n);
	}
	printf("bench_history: (a year of one value a minute written in %.1f s, raw rows past 7 "
	       "days moved out)\n", built / 1000);
	gw_history_close(h);
	free(p);
	return 0;
}

/* pages in use after a day of levels (1 Hz) and features (a block every 16.4 s), and after
 * an hour of spectra and map rows */
static int day_size(const char *path, double *levels_mb, double *spectra_mb_per_hour,
		    double *thinned_mb_per_hour)
{
	static float amp[N_BINS], map_amp[MAP_BINS];
	struct gw_history *h;
	char err[GW_ERR_MAX];
	json_t *units;

	if (gw_history_open(path, GW_HISTORY_WRITE, &h, err) < 0) {
		fprintf(stderr, "%s\n", err);
		return 1;
	}
	for (int i = 0; i < N_BINS; i++)
		amp[i] = 0.01f + 1e-4f * (float)(i % 97);
	double next_block = BLOCK_S;
	uint64_t blocks = 0;

	for (int s = 1; s <= 86400; s++) {
		if (s % 60 == 1)
			gw_history_begin(h, err);
		json_t *m = levels_msg((uint64_t)s, s, &units);

		gw_history_add_message(h, "levels", m, units, T0 + s * 1000ll, NULL, err);
		json_decref(m);
		json_decref(units);
		while (next_block <= s) {
			m = features_msg(blocks++, next_block, &units);
			gw_history_add_message(h, "features", m, units,
					       T0 + (int64_t)llround(next_block * 1000), NULL, err);
			json_decref(m);
			json_decref(units);
			next_block += BLOCK_S;
		}
		if (s % 60 == 0 && gw_history_commit(h, err) < 0) {
			fprintf(stderr, "%s\n", err);
			return 1;
		}
	}
	*levels_mb = (double)gw_history_used_bytes(h) / 1048576.0;
	gw_history_begin(h, err);
	for (double t = BLOCK_S; t <= 3600; t += BLOCK_S)
		for (int s = 0; s < 3; s++)
			gw_history_add_spectrum(h, "rig1", sensors[s], T0 + (int64_t)(t * 1000), 0, 890,
						1.0 / 48, N_BINS, amp, err);
	bool kept;

	for (double t = MAP_S; t <= 3600; t += MAP_S)
		gw_history_add_map_row(h, "rig1", T0 + (int64_t)((t - MAP_S) * 1000),
				       T0 + (int64_t)(t * 1000), 890 + 20 * sin(t / 60), 0.25, MAP_BINS,
				       map_amp, &kept, err);
	gw_history_commit(h, err);
	*spectra_mb_per_hour = (double)gw_history_used_bytes(h) / 1048576.0 - *levels_mb;
	/* that hour once it is older than spectra_all_hours: thinned as the defaults say */
	struct gw_history_retention ret, thin = { 0 };

	gw_history_retention_default(&ret);
	thin.spectra_all_ms = ret.spectra_all_ms;
	thin.spectra_every_ms = ret.spectra_every_ms;
	if (gw_history_retain(h, &thin, T0 + 3600000 + ret.spectra_all_ms + 1, NULL, err) < 0) {
		fprintf(stderr, "%s\n", err);
		gw_history_close(h);
		return 1;
	}
	*thinned_mb_per_hour = (double)gw_history_used_bytes(h) / 1048576.0 - *levels_mb;
	gw_history_close(h);
	return 0;
}

int main(int argc, char **argv)
{
	char dir[] = "/tmp/gw-bench-history.XXXXXX", path[64];
	const double hours = argc > 1 ? atof(argv[1]) : 1;
	double mb, levels_mb, spectra_mb, thinned_mb;
	int r = 1;

	if (!mkdtemp(dir))
		return 1;
	snprintf(path, sizeof path, "%s/w.sqlite", dir);
	/* the writer thread logs what it opens on stderr: not a figure */
	fflush(stderr);
	const int saved = dup(2), null = open("/dev/null", O_WRONLY | O_CLOEXEC);

	if (null >= 0)
		dup2(null, 2);
	const double cpu = writer_cost(path, hours * 3600, &mb);

	if (saved >= 0) {
		dup2(saved, 2);
		close(saved);
	}
	if (null >= 0)
		close(null);

	if (cpu < 0)
		goto out;
	printf("bench_history: writer, %.2g h of the 4-channel live stream (levels 1 Hz, features "
	       "and 3 spectra per 16.4 s block, map rows, status): %.2f s CPU = %.3f %% of a core "
	       "live; %.0f MB written\n", hours, cpu, 100 * cpu / (hours * 3600), mb);
	snprintf(path, sizeof path, "%s/y.sqlite", dir);
	if (year_trend(path))
		goto out;
	snprintf(path, sizeof path, "%s/d.sqlite", dir);
	if (day_size(path, &levels_mb, &spectra_mb, &thinned_mb))
		goto out;
	printf("bench_history: per machine-day, levels (15 values a second) and features (117 a "
	       "block): %.1f MB (raw rows and rollups)\n", levels_mb);
	printf("bench_history: per machine-day, block spectra (3 x 12289 bins a block) and map "
	       "rows at steady speed: %.0f MB every block's (an hour: %.1f MB, times 24), %.0f MB "
	       "thinned to one per 10 min after an hour (the defaults)\n", 24 * spectra_mb,
	       spectra_mb, 24 * thinned_mb);
	r = 0;
out:
	for (const char *f = "wyd"; *f; f++) {
		static const char *const ext[] = { "", "-wal", "-shm" };

		for (int e = 0; e < 3; e++) {
			snprintf(path, sizeof path, "%s/%c.sqlite%s", dir, *f, ext[e]);
			unlink(path);
		}
	}
	rmdir(dir);
	return r;
}
