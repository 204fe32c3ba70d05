/* The history: an SQLite database (WAL mode) of what gearwatchd measured, written by the
 * daemon's history thread (daemon/history.h) and read by `gearwatch history` and `gearwatch
 * web`. Times are int64 milliseconds since the Unix epoch, the time of MEASUREMENT (live: the
 * wall clock of the sample; replay: the recording's start + the stream offset).
 *
 * What it holds (schema version GW_HISTORY_SCHEMA, in the meta table):
 *   series    one row per (machine, name): a level or a feature, its unit and kind
 *             ("levels", "features")
 *   points    raw values (series, t_ms, value), WITHOUT ROWID keyed by series and time
 *   minute,   rollups of the raw values per minute and per hour: min, max, sum, n (mean =
 *   hour      sum / n) of the raw values stored, exact at every commit (the writer keeps each
 *             series' current rows in memory and writes them at the commit, as they would be
 *             had every point updated them), so that the raw rows can go and their trend
 *             stays exact
 *   alarms    alarm messages as published, with "time_ms"
 *   latest    the last message per machine and kind ("levels", "features", "alarm", "status")
 *   spectra   the block order spectrum of every accelerometer (float32 amplitudes, m/s^2
 *             peak, bin i at i * order_step)
 *   ordermap  order-map rows of the first accelerometer, in stretches of continuous stream;
 *             a row is kept when the speed moved by GW_HISTORY_MAP_RPM_STEP since the last
 *             one kept, or GW_HISTORY_MAP_KEEP_MS passed (a steady machine makes few rows)
 *
 * The writer batches: everything between gw_history_begin and gw_history_commit is one
 * transaction, through statements prepared once at open. A reader sees a batch whole at its
 * commit, never a part of it; the writer's own connection, inside a batch, may not yet see
 * its latest points and their rollups (they are written by 16 and at the commit). A failed
 * write (a full disk: -ENOSPC) rolls the batch back whole; the next one tries again. Retention
 * (gw_history_retain) deletes raw rows, spectra and map rows past their age, counted back
 * from the newest measurement stored (so that a replayed old recording keeps its raw rows),
 * and enforces a size bound by dropping the oldest raw data first (rollups and alarms stay).
 *
 * Every function returns 0 or a negative errno and leaves "PATH: what went wrong" in err. */
#ifndef GW_HISTORY_H
#define GW_HISTORY_H

#include <jansson.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "base/err.h"

#define GW_HISTORY_SCHEMA 1
#define GW_HISTORY_MAP_RPM_STEP 0.01      /* relative speed change that keeps a map row */
#define GW_HISTORY_MAP_KEEP_MS 60000      /* and at least one row a minute */
#define GW_HISTORY_SWEEP 0.10             /* a stretch is a sweep when its speed moved 10 % */

/* --- the reader contract (shared with gearwatch web; names and meaning fixed) ------------- */

struct gw_history;

enum gw_history_mode { GW_HISTORY_READ, GW_HISTORY_WRITE };
/* READ opens an existing database read-only (SQLITE_OPEN_READONLY, works while the daemon
 * writes it in WAL mode; a database of another schema version is refused with a message);
 * WRITE creates or upgrades it. 0 or negative errno with err. */
int gw_history_open(const char *path, enum gw_history_mode mode, struct gw_history **out,
		    char err[GW_ERR_MAX]);
void gw_history_close(struct gw_history *h);

/* Every stored series (a level or a feature of one machine). kind "levels" or "features";
 * name as in the messages ("ring_a.rms", "ring_a.vel_rms", ...), unit as the analysis says
 * ("m/s^2", "mm/s", "" ...). fn returning non-zero stops the walk (that value returned). */
struct gw_history_series_info {
	char machine[32], name[64], unit[16], kind[12];
	int64_t first_ms, last_ms;
	uint64_t count;               /* raw points stored now */
};
typedef int (*gw_history_series_fn)(const struct gw_history_series_info *s, void *user);
int gw_history_series(struct gw_history *h, const char *machine /* NULL: all */,
		      gw_history_series_fn fn, void *user, char err[GW_ERR_MAX]);

/* A trend: [from_ms, to_ms) cut into `points` buckets of equal width; per bucket with data
 * its start time, min, mean, max and the number of raw points behind it (from the raw rows,
 * or the per-minute / per-hour rollups when the range is long or the raw rows are gone).
 * Buckets without data are left out. out has room for `points`; *n_out set. -ENOENT with
 * err when the series does not exist, -EINVAL for a bad range or points == 0. */
struct gw_history_point { int64_t t_ms; double min, mean, max; uint64_t n; };
int gw_history_trend(struct gw_history *h, const char *machine, const char *name,
		     int64_t from_ms, int64_t to_ms, size_t points,
		     struct gw_history_point *out, size_t *n_out, char err[GW_ERR_MAX]);

/* Alarm messages (as published, with "time_ms" added) in [from_ms, to_ms), newest first, at
 * most limit. The json is borrowed for the call. */
typedef int (*gw_history_json_fn)(const json_t *msg, void *user);
int gw_history_alarms(struct gw_history *h, const char *machine /* NULL: all */,
		      int64_t from_ms, int64_t to_ms, size_t limit,
		      gw_history_json_fn fn, void *user, char err[GW_ERR_MAX]);

/* The last message of a kind ("levels", "features", "alarm", "status") per machine, as
 * published with "time_ms" added, for a page that shows the state while the daemon is down. */
int gw_history_latest(struct gw_history *h, const char *machine /* NULL: all */,
		      const char *kind, gw_history_json_fn fn, void *user,
		      char err[GW_ERR_MAX]);

/* The block order spectrum nearest at_ms (INT64_MAX: the latest) of one accelerometer
 * (sensor NULL: the first) of a machine: amplitude per order bin, bin i at i * order_step,
 * in m/s^2 peak, with the block's mean input rpm and index. amp stays valid until the next
 * call on h. -ENOENT when there is none. */
struct gw_history_spectrum {
	int64_t t_ms;
	char machine[32], sensor[32];
	uint64_t block;
	double rpm, order_step;
	size_t n;
	const float *amp;
};
int gw_history_spectrum(struct gw_history *h, const char *machine, const char *sensor,
			int64_t at_ms, struct gw_history_spectrum *out, char err[GW_ERR_MAX]);

/* The order map rows (on_map of dsp/analysis.h: one spectrum of the first accelerometer per
 * map_revs revolutions, with its rpm) of the last sweep at or before at_ms: rows of one
 * continuous stretch of the stream in which the speed changed by more than 10 %, oldest
 * first. Each row: t_ms, rpm, order_step, n, amp (valid during the call). -ENOENT none. */
struct gw_history_map_row { int64_t t_ms; double rpm, order_step; size_t n; const float *amp; };
typedef int (*gw_history_map_fn)(const struct gw_history_map_row *row, void *user);
int gw_history_ordermap(struct gw_history *h, const char *machine, int64_t at_ms,
			gw_history_map_fn fn, void *user, char err[GW_ERR_MAX]);

/* --- more for readers -------------------------------------------------------------------- */

const char *gw_history_path(const struct gw_history *h);

/* Bytes of the database file and its WAL; pages in use (what the size bound counts). */
uint64_t gw_history_file_bytes(const struct gw_history *h);
uint64_t gw_history_used_bytes(struct gw_history *h);

/* The spectra stored for a machine (NULL: all): one call per (machine, sensor) with the
 * count and the first and last time, for `gearwatch history series`. */
typedef int (*gw_history_spectra_fn)(const char *machine, const char *sensor, uint64_t count,
				     int64_t first_ms, int64_t last_ms, void *user);
int gw_history_spectra_list(struct gw_history *h, const char *machine,
			    gw_history_spectra_fn fn, void *user, char err[GW_ERR_MAX]);

/* PRAGMA integrity_check: 0 when "ok", else -EIO with its first complaint in err. */
int gw_history_check(struct gw_history *h, char err[GW_ERR_MAX]);

/* --- the writer (GW_HISTORY_WRITE) -------------------------------------------------------- */

int gw_history_begin(struct gw_history *h, char err[GW_ERR_MAX]);
/* Commit the batch; on failure it is rolled back whole (nothing of it stays). */
int gw_history_commit(struct gw_history *h, char err[GW_ERR_MAX]);
/* Give up the open batch (after a failed write inside it). */
void gw_history_rollback(struct gw_history *h);

/* One value of a series, created on first use (unit updated when it changes). A value at a
 * time the series already has is ignored (a recording replayed twice counts once). The row
 * may go into the table with later ones: a write that fails is reported by a later call of
 * the batch or by its commit, and the batch is rolled back whole as for any failure. */
int gw_history_add_point(struct gw_history *h, const char *machine, const char *kind,
			 const char *name, const char *unit, int64_t t_ms, double value,
			 char err[GW_ERR_MAX]);

/* A published message of kind ("features", "levels", "alarm", "status", or any later one)
 * measured at t_ms, its "machine" from its header: stored as the latest of its kind, with
 * "time_ms" set; an alarm also into the alarms; and every finite number of the object named
 * like the kind (msg.features, msg.levels) as a point of the series of that name (features)
 * or of "KIND.NAME" (any other kind: "levels.ring_a.rms", as the threshold rules name the
 * levels), with its unit from units (an object name -> unit string, NULL: ""). points_out
 * (may be NULL) gets
 * the number of points stored. */
int gw_history_add_message(struct gw_history *h, const char *kind, const json_t *msg,
			   const json_t *units, int64_t t_ms, size_t *points_out,
			   char err[GW_ERR_MAX]);

int gw_history_add_spectrum(struct gw_history *h, const char *machine, const char *sensor,
			    int64_t t_ms, uint64_t block, double rpm, double order_step,
			    size_t n, const float *amp, char err[GW_ERR_MAX]);

/* An order-map row covering [t_start_ms, t_end_ms] of measurement: a row that does not
 * start where the last one of its machine ended (a gap, a new stream) begins a new stretch.
 * *kept (may be NULL) says whether it was stored (see GW_HISTORY_MAP_RPM_STEP). */
int gw_history_add_map_row(struct gw_history *h, const char *machine, int64_t t_start_ms,
			   int64_t t_end_ms, double rpm, double order_step, size_t n,
			   const float *amp, bool *kept, char err[GW_ERR_MAX]);

/* Ages in ms, 0 = for ever. */
struct gw_history_retention {
	int64_t raw_ms;               /* raw points (levels and features) */
	int64_t minute_ms, hour_ms;   /* rollups */
	int64_t spectra_ms;           /* spectra and order-map rows */
	uint64_t spectra_count;       /* spectra per (machine, sensor), 0: no limit */
	int64_t spectra_all_ms;       /* every block's spectrum this long; older ones thinned */
	int64_t spectra_every_ms;     /* to one per this span (and those of alarm changes); 0:
				       * never thinned */
	uint64_t max_bytes;           /* pages in use, 0: no bound */
};
/* The defaults: raw 7 days, per-minute 365 days, per-hour for ever, spectra 30 days (every
 * block's for an hour, then one per 10 minutes and those of alarm changes), no count, no
 * size bound. */
void gw_history_retention_default(struct gw_history_retention *r);

struct gw_history_retain_stats {
	uint64_t points, minutes, hours, spectra, map_rows; /* deleted by age or count */
	uint64_t size_points, size_spectra, size_map_rows;  /* deleted for the size bound */
	bool over_size;                                     /* still above it: nothing raw left */
};
/* One pass of retention in its own transaction; now_ms: where ages count from (0: the newest
 * measurement stored). Adds to st (may be NULL). */
int gw_history_retain(struct gw_history *h, const struct gw_history_retention *r,
		      int64_t now_ms, struct gw_history_retain_stats *st, char err[GW_ERR_MAX]);

#endif
