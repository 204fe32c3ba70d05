#include "history.h"

#include <errno.h>
#include <limits.h>
#include <math.h>
#include <sqlite3.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#define MINUTE_MS 60000
#define HOUR_MS 3600000
#define SERIES_HASH 1024
#define MAX_MAP_MACHINES 16
#define SIZE_CHUNK_MS HOUR_MS       /* the size bound drops raw data an hour at a time */
#define ROLL_ROWS 16                /* rollup rows a commit writes per statement */
#define POINT_ROWS 16               /* new raw rows per statement */
#define POINTS_HELD 64              /* new raw rows held before they are written */

/* Version 1. Times are ms since the epoch (of measurement). The rollups keep the sum rather
 * than the mean so that merging a point (or a replay of the same minute) stays exact. */
static const char schema_sql[] =
	"CREATE TABLE meta(key TEXT PRIMARY KEY, value TEXT NOT NULL) WITHOUT ROWID;"
	"CREATE TABLE series(id INTEGER PRIMARY KEY, machine TEXT NOT NULL, name TEXT NOT NULL,"
	" unit TEXT NOT NULL DEFAULT '', kind TEXT NOT NULL, n_raw INTEGER NOT NULL DEFAULT 0,"
	" UNIQUE(machine, name));"
	"CREATE TABLE points(series INTEGER NOT NULL, t_ms INTEGER NOT NULL, value REAL NOT NULL,"
	" PRIMARY KEY(series, t_ms)) WITHOUT ROWID;"
	"CREATE TABLE minute(series INTEGER NOT NULL, t_ms INTEGER NOT NULL, vmin REAL NOT NULL,"
	" vmax REAL NOT NULL, vsum REAL NOT NULL, n INTEGER NOT NULL,"
	" PRIMARY KEY(series, t_ms)) WITHOUT ROWID;"
	"CREATE TABLE hour(series INTEGER NOT NULL, t_ms INTEGER NOT NULL, vmin REAL NOT NULL,"
	" vmax REAL NOT NULL, vsum REAL NOT NULL, n INTEGER NOT NULL,"
	" PRIMARY KEY(series, t_ms)) WITHOUT ROWID;"
	"CREATE TABLE alarms(id INTEGER PRIMARY KEY, machine TEXT NOT NULL, t_ms INTEGER NOT NULL,"
	" msg TEXT NOT NULL);"
	"CREATE INDEX alarms_t ON alarms(t_ms);"
	"CREATE TABLE latest(machine TEXT NOT NULL, kind TEXT NOT NULL, t_ms INTEGER NOT NULL,"
	" msg TEXT NOT NULL, PRIMARY KEY(machine, kind)) WITHOUT ROWID;"
	"CREATE TABLE spectra(id INTEGER PRIMARY KEY, machine TEXT NOT NULL, sensor TEXT NOT NULL,"
	" t_ms INTEGER NOT NULL, block INTEGER NOT NULL, rpm REAL, order_step REAL NOT NULL,"
	" n INTEGER NOT NULL, amp BLOB NOT NULL);"
	"CREATE INDEX spectra_at ON spectra(machine, sensor, t_ms);"
	"CREATE TABLE spectra_sensors(machine TEXT NOT NULL, sensor TEXT NOT NULL,"
	" accel INTEGER NOT NULL, PRIMARY KEY(machine, sensor)) WITHOUT ROWID;"
	"CREATE TABLE ordermap(id INTEGER PRIMARY KEY, machine TEXT NOT NULL,"
	" t_ms INTEGER NOT NULL, stretch INTEGER NOT NULL, rpm REAL, order_step REAL NOT NULL,"
	" n INTEGER NOT NULL, amp BLOB NOT NULL);"
	"CREATE INDEX ordermap_at ON ordermap(machine, t_ms);";

enum stmt {
	S_SERIES_GET, S_SERIES_ADD, S_SERIES_UNIT, S_SERIES_COUNT,
	S_POINT, S_POINT_LAST, S_MINUTE, S_HOUR, S_MINUTE_GET, S_HOUR_GET, S_MINUTE_LAST, S_HOUR_LAST,
	S_ALARM, S_LATEST, S_SPECTRUM, S_SENSOR, S_MAP,
	S_COUNT
};

static const char *const stmt_sql[S_COUNT] = {
	[S_SERIES_GET] = "SELECT id, unit FROM series WHERE machine = ?1 AND name = ?2",
	[S_SERIES_ADD] = "INSERT INTO series(machine, name, unit, kind) VALUES(?1, ?2, ?3, ?4)",
	[S_SERIES_UNIT] = "UPDATE series SET unit = ?2 WHERE id = ?1",
	[S_SERIES_COUNT] = "UPDATE series SET n_raw = max(0, n_raw + ?2) WHERE id = ?1",
	[S_POINT] = "INSERT OR IGNORE INTO points(series, t_ms, value) VALUES(?1, ?2, ?3)",
	[S_POINT_LAST] = "SELECT max(t_ms) FROM points WHERE series = ?1",
	/* a rollup row as the writer keeps it in memory (struct rollup): written whole */
	[S_MINUTE] = "INSERT INTO minute(series, t_ms, vmin, vmax, vsum, n) VALUES(?1, ?2, ?3, ?4, ?5, ?6)"
		     " ON CONFLICT(series, t_ms) DO UPDATE SET vmin = excluded.vmin,"
		     " vmax = excluded.vmax, vsum = excluded.vsum, n = excluded.n",
	[S_HOUR] = "INSERT INTO hour(series, t_ms, vmin, vmax, vsum, n) VALUES(?1, ?2, ?3, ?4, ?5, ?6)"
		   " ON CONFLICT(series, t_ms) DO UPDATE SET vmin = excluded.vmin,"
		   " vmax = excluded.vmax, vsum = excluded.vsum, n = excluded.n",
	[S_MINUTE_GET] = "SELECT vmin, vmax, vsum, n FROM minute WHERE series = ?1 AND t_ms = ?2",
	[S_HOUR_GET] = "SELECT vmin, vmax, vsum, n FROM hour WHERE series = ?1 AND t_ms = ?2",
	[S_MINUTE_LAST] = "SELECT max(t_ms) FROM minute WHERE series = ?1",
	[S_HOUR_LAST] = "SELECT max(t_ms) FROM hour WHERE series = ?1",
	[S_ALARM] = "INSERT INTO alarms(machine, t_ms, msg) VALUES(?1, ?2, ?3)",
	/* a replay of an older recording does not replace what a later measurement left */
	[S_LATEST] = "INSERT INTO latest(machine, kind, t_ms, msg) VALUES(?1, ?2, ?3, ?4)"
		     " ON CONFLICT(machine, kind) DO UPDATE SET t_ms = excluded.t_ms, msg = excluded.msg"
		     " WHERE excluded.t_ms >= latest.t_ms",
	[S_SPECTRUM] = "INSERT INTO spectra(machine, sensor, t_ms, block, rpm, order_step, n, amp)"
		       " VALUES(?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)",
	[S_SENSOR] = "INSERT OR IGNORE INTO spectra_sensors(machine, sensor, accel)"
		     " VALUES(?1, ?2, (SELECT count(*) FROM spectra_sensors WHERE machine = ?1))",
	[S_MAP] = "INSERT INTO ordermap(machine, t_ms, stretch, rpm, order_step, n, amp)"
		  " VALUES(?1, ?2, ?3, ?4, ?5, ?6, ?7)",
};

/* The rollup row (per minute or per hour) a series' points go into now, kept in memory so
 * that a point costs one INSERT instead of an INSERT and two upserts: the row is written
 * whole when the points move on to the next minute (hour) and at every commit, so that what
 * a reader sees at a commit is what a write per point made. It starts from the row in the
 * table (read once) unless the table cannot hold one (past `last`), and adds the points in
 * the order they came, as the upsert per point did, to the same bits. */
enum { R_MINUTE, R_HOUR, R_COUNT };

struct rollup {
	int64_t t;                  /* the start of its minute (hour); valid only when `valid` */
	double vmin, vmax, vsum;
	int64_t n;                  /* 0: no row yet */
	int64_t last;               /* no row of this series in the table starts after this */
	bool valid;                 /* holds the row at t as the open batch has it */
	bool dirty;                 /* changed since written */
};

struct series_entry {
	struct series_entry *next;
	int64_t id;
	int64_t pending;            /* points added in the open batch, not yet in n_raw */
	int64_t raw_last;           /* no raw row of this series in the table after this */
	struct rollup roll[R_COUNT];
	char unit[16];
	char key[];                 /* machine '\0' name '\0' */
};

struct map_state {
	char machine[32];
	int64_t last_end_ms;
	int64_t stretch;
	int64_t kept_ms;
	double kept_rpm;
	bool kept_any;
};

struct gw_history {
	sqlite3 *db;
	char path[4096];
	enum gw_history_mode mode;
	sqlite3_stmt *st[S_COUNT];
	sqlite3_stmt *roll_rows[2];  /* ROLL_ROWS rollup rows in one statement, per table */
	sqlite3_stmt *point_rows;    /* POINT_ROWS raw rows in one statement */
	/* raw rows that cannot be in the table yet (after their series' raw_last), written
	 * POINT_ROWS to a statement when enough are held, before a point that may be a
	 * repeat and at the commit */
	struct held_point { int64_t id, t_ms; double value; } held[POINTS_HELD];
	size_t n_held;
	struct series_entry *series[SERIES_HASH];
	int64_t newest_ms;
	int64_t next_stretch;
	struct map_state map[MAX_MAP_MACHINES];
	size_t n_map;
	float *amp;                 /* the last spectrum read (gw_history_spectrum) */
	size_t amp_cap;
	bool in_batch;
};

static int rollups_write(struct gw_history *h, char err[GW_ERR_MAX]);
static int points_write(struct gw_history *h, char err[GW_ERR_MAX]);

/* --- errors -------------------------------------------------------------------------------- */

static int errno_of(int rc)
{
	switch (rc & 0xff) {
	case SQLITE_OK:
	case SQLITE_DONE:
	case SQLITE_ROW:
		return 0;
	case SQLITE_FULL:
		return -ENOSPC;
	case SQLITE_NOMEM:
		return -ENOMEM;
	case SQLITE_BUSY:
	case SQLITE_LOCKED:
		return -EBUSY;
	case SQLITE_READONLY:
		return -EROFS;
	case SQLITE_PERM:
	case SQLITE_AUTH:
		return -EACCES;
	case SQLITE_CANTOPEN:
		return -ENOENT;
	case SQLITE_CORRUPT:
	case SQLITE_NOTADB:
		return -EBADMSG;
	case SQLITE_CONSTRAINT:
	case SQLITE_MISMATCH:
	case SQLITE_RANGE:
		return -EINVAL;
	default:
		return -EIO;
	}
}

/* "PATH: what: why" from the connection's last error; returns the errno. */
static int fail(struct gw_history *h, int rc, const char *what, char err[GW_ERR_MAX])
{
	const int e = errno_of(rc) ? errno_of(rc) : -EIO;

	if (e == -ENOSPC)
		gw_errf(err, "%s: %s: %s (database or disk is full)", h->path, what, strerror(ENOSPC));
	else
		gw_errf(err, "%s: %s: %s", h->path, what, h->db ? sqlite3_errmsg(h->db) : sqlite3_errstr(rc));
	return e;
}

static int exec(struct gw_history *h, const char *sql, const char *what, char err[GW_ERR_MAX])
{
	const int rc = sqlite3_exec(h->db, sql, NULL, NULL, NULL);

	return rc == SQLITE_OK ? 0 : fail(h, rc, what, err);
}

/* A one-off statement (readers, retention): prepared, used, finalized by the caller. */
static int prepare(struct gw_history *h, const char *sql, sqlite3_stmt **st, char err[GW_ERR_MAX])
{
	const int rc = sqlite3_prepare_v2(h->db, sql, -1, st, NULL);

	return rc == SQLITE_OK ? 0 : fail(h, rc, "cannot prepare a query", err);
}

/* Step a statement that returns no row (or whose rows are not wanted), then reset it. */
static int run(struct gw_history *h, sqlite3_stmt *st, const char *what, char err[GW_ERR_MAX])
{
	int rc = sqlite3_step(st);

	while (rc == SQLITE_ROW)
		rc = sqlite3_step(st);
	sqlite3_reset(st);
	return rc == SQLITE_DONE ? 0 : fail(h, rc, what, err);
}

static int64_t query_int(struct gw_history *h, const char *sql, int64_t fallback)
{
	sqlite3_stmt *st;
	int64_t v = fallback;

	if (sqlite3_prepare_v2(h->db, sql, -1, &st, NULL) != SQLITE_OK)
		return fallback;
	if (sqlite3_step(st) == SQLITE_ROW && sqlite3_column_type(st, 0) != SQLITE_NULL)
		v = sqlite3_column_int64(st, 0);
	sqlite3_finalize(st);
	return v;
}

/* --- open and close ------------------------------------------------------------------------ */

static int schema_version(struct gw_history *h, int *version, char err[GW_ERR_MAX])
{
	sqlite3_stmt *st;
	int rc;

	*version = 0;
	if (query_int(h, "SELECT count(*) FROM sqlite_master WHERE type = 'table' AND name = 'meta'",
		      -1) <= 0) {
		const int64_t tables = query_int(h, "SELECT count(*) FROM sqlite_master", -1);

		if (tables < 0)
			return fail(h, sqlite3_errcode(h->db), "cannot read as an SQLite database", err);
		*version = tables == 0 ? 0 : -1;
		return 0;
	}
	rc = prepare(h, "SELECT value FROM meta WHERE key = 'schema_version'", &st, err);
	if (rc < 0)
		return rc;
	if (sqlite3_step(st) == SQLITE_ROW)
		*version = (int)strtol((const char *)sqlite3_column_text(st, 0), NULL, 10);
	else
		*version = -1;
	sqlite3_finalize(st);
	return 0;
}

static int create_schema(struct gw_history *h, char err[GW_ERR_MAX])
{
	char sql[sizeof schema_sql + 256];
	int r;

	snprintf(sql, sizeof sql, "BEGIN IMMEDIATE;%sINSERT INTO meta VALUES('schema_version', '%d');"
		 "INSERT INTO meta VALUES('created_by', 'gearwatchd');COMMIT;", schema_sql,
		 GW_HISTORY_SCHEMA);
	r = exec(h, sql, "cannot create the history tables", err);
	if (r < 0)
		sqlite3_exec(h->db, "ROLLBACK", NULL, NULL, NULL);
	return r;
}

int gw_history_open(const char *path, enum gw_history_mode mode, struct gw_history **out,
		    char err[GW_ERR_MAX])
{
	struct gw_history *h = calloc(1, sizeof *h);
	struct stat sb;
	int version, r, rc;

	*out = NULL;
	if (!h)
		return -ENOMEM;
	snprintf(h->path, sizeof h->path, "%s", path);
	h->mode = mode;
	if (mode == GW_HISTORY_READ) {
		if (stat(path, &sb) < 0) {
			r = -errno;
			gw_errf(err, "%s: %s (expected the history database gearwatchd writes, "
				"[history] path)", path, strerror(errno));
			goto fail;
		}
		if (!S_ISREG(sb.st_mode)) {
			r = -EINVAL;
			gw_errf(err, "%s: not a file (expected the history database gearwatchd "
				"writes)", path);
			goto fail;
		}
	}
	rc = sqlite3_open_v2(path, &h->db, mode == GW_HISTORY_READ ? SQLITE_OPEN_READONLY :
			     SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, NULL);
	if (rc != SQLITE_OK) {
		r = fail(h, rc, "cannot open", err);
		goto fail;
	}
	sqlite3_extended_result_codes(h->db, 0);
	/* a reader waits out a writer's checkpoint rather than failing at once */
	sqlite3_busy_timeout(h->db, 5000);
	r = schema_version(h, &version, err);
	if (r < 0)
		goto fail;
	if (version < 0 || (version == 0 && mode == GW_HISTORY_READ)) {
		r = -EINVAL;
		gw_errf(err, "%s: not a gearwatch history (no schema version in a meta table)", path);
		goto fail;
	}
	if (version > GW_HISTORY_SCHEMA || (version && version < GW_HISTORY_SCHEMA &&
					    mode == GW_HISTORY_READ)) {
		r = -EPROTONOSUPPORT;
		gw_errf(err, "%s: history schema version %d; this gearwatch %s version %d", path,
			version, mode == GW_HISTORY_READ ? "reads" : "writes", GW_HISTORY_SCHEMA);
		goto fail;
	}
	if (mode == GW_HISTORY_READ) {
		*out = h;
		return 0;
	}
	/* incremental auto-vacuum lets the size bound give pages back to the file system; it
	 * must be set before the first table exists */
	if (version == 0 && (r = exec(h, "PRAGMA auto_vacuum = INCREMENTAL", "cannot set up", err)) < 0)
		goto fail;
	r = exec(h, "PRAGMA journal_mode = WAL", "cannot switch to WAL mode", err);
	if (r < 0)
		goto fail;
	/* WAL + NORMAL: a crashed process loses nothing committed, a power loss at most the last
	 * transactions, and the file is never corrupt; temp tables in memory: no file outside
	 * the state directory; the WAL is cut back after a checkpoint */
	r = exec(h, "PRAGMA synchronous = NORMAL; PRAGMA temp_store = MEMORY;"
		 "PRAGMA journal_size_limit = 67108864", "cannot set up", err);
	if (r < 0)
		goto fail;
	if (version == 0 && (r = create_schema(h, err)) < 0)
		goto fail;
	for (int i = 0; i < S_COUNT; i++) {
		rc = sqlite3_prepare_v3(h->db, stmt_sql[i], -1, SQLITE_PREPARE_PERSISTENT, &h->st[i], NULL);
		if (rc != SQLITE_OK) {
			r = fail(h, rc, "cannot prepare the writer's statements", err);
			goto fail;
		}
	}
	for (int i = 0; i < 2; i++) {
		char sql[200 + ROLL_ROWS * 24];
		int at = snprintf(sql, sizeof sql, "INSERT INTO %s(series, t_ms, vmin, vmax, vsum, n)"
				  " VALUES", i ? "hour" : "minute");

		for (int k = 0; k < ROLL_ROWS; k++)
			at += snprintf(sql + at, sizeof sql - (size_t)at, "%s(?,?,?,?,?,?)", k ? "," : "");
		snprintf(sql + at, sizeof sql - (size_t)at, " ON CONFLICT(series, t_ms) DO UPDATE SET"
			 " vmin = excluded.vmin, vmax = excluded.vmax, vsum = excluded.vsum,"
			 " n = excluded.n");
		rc = sqlite3_prepare_v3(h->db, sql, -1, SQLITE_PREPARE_PERSISTENT, &h->roll_rows[i], NULL);
		if (rc != SQLITE_OK) {
			r = fail(h, rc, "cannot prepare the writer's statements", err);
			goto fail;
		}
	}
	{
		char sql[100 + POINT_ROWS * 10];
		int at = snprintf(sql, sizeof sql, "INSERT INTO points(series, t_ms, value) VALUES");

		for (int k = 0; k < POINT_ROWS; k++)
			at += snprintf(sql + at, sizeof sql - (size_t)at, "%s(?,?,?)", k ? "," : "");
		rc = sqlite3_prepare_v3(h->db, sql, -1, SQLITE_PREPARE_PERSISTENT, &h->point_rows, NULL);
		if (rc != SQLITE_OK) {
			r = fail(h, rc, "cannot prepare the writer's statements", err);
			goto fail;
		}
	}
	h->newest_ms = query_int(h, "SELECT max(t_ms) FROM latest", 0);
	h->next_stretch = query_int(h, "SELECT max(stretch) FROM ordermap", 0) + 1;
	*out = h;
	return 0;
fail:
	gw_history_close(h);
	return r;
}

static void series_cache_clear(struct gw_history *h)
{
	for (size_t i = 0; i < SERIES_HASH; i++) {
		for (struct series_entry *e = h->series[i], *n; e; e = n) {
			n = e->next;
			free(e);
		}
		h->series[i] = NULL;
	}
}

void gw_history_close(struct gw_history *h)
{
	if (!h)
		return;
	if (h->in_batch)
		gw_history_rollback(h);
	for (int i = 0; i < S_COUNT; i++)
		sqlite3_finalize(h->st[i]);
	for (int i = 0; i < 2; i++)
		sqlite3_finalize(h->roll_rows[i]);
	sqlite3_finalize(h->point_rows);
	series_cache_clear(h);
	/* the last connection to close checkpoints the WAL and removes it */
	sqlite3_close(h->db);
	free(h->amp);
	free(h);
}

const char *gw_history_path(const struct gw_history *h)
{
	return h->path;
}

uint64_t gw_history_file_bytes(const struct gw_history *h)
{
	char wal[sizeof h->path + 8];
	struct stat sb;
	uint64_t n = 0;

	if (stat(h->path, &sb) == 0)
		n += (uint64_t)sb.st_size;
	snprintf(wal, sizeof wal, "%s-wal", h->path);
	if (stat(wal, &sb) == 0)
		n += (uint64_t)sb.st_size;
	return n;
}

uint64_t gw_history_used_bytes(struct gw_history *h)
{
	const int64_t pages = query_int(h, "PRAGMA page_count", 0);
	const int64_t free_pages = query_int(h, "PRAGMA freelist_count", 0);
	const int64_t size = query_int(h, "PRAGMA page_size", 4096);

	return pages > free_pages ? (uint64_t)(pages - free_pages) * (uint64_t)size : 0;
}

int gw_history_check(struct gw_history *h, char err[GW_ERR_MAX])
{
	sqlite3_stmt *st;
	int r = prepare(h, "PRAGMA integrity_check", &st, err);

	if (r < 0)
		return r;
	if (sqlite3_step(st) != SQLITE_ROW) {
		r = fail(h, sqlite3_errcode(h->db), "integrity check", err);
	} else if (strcmp((const char *)sqlite3_column_text(st, 0), "ok") != 0) {
		gw_errf(err, "%s: integrity check: %s", h->path, sqlite3_column_text(st, 0));
		r = -EIO;
	}
	sqlite3_finalize(st);
	return r;
}

/* --- writing ------------------------------------------------------------------------------- */

int gw_history_begin(struct gw_history *h, char err[GW_ERR_MAX])
{
	int r;

	if (h->mode != GW_HISTORY_WRITE) {
		gw_errf(err, "%s: opened read-only", h->path);
		return -EROFS;
	}
	if (h->in_batch)
		return 0;
	r = exec(h, "BEGIN IMMEDIATE", "cannot begin a batch", err);
	if (r == 0)
		h->in_batch = true;
	return r;
}

void gw_history_rollback(struct gw_history *h)
{
	if (!sqlite3_get_autocommit(h->db))
		sqlite3_exec(h->db, "ROLLBACK", NULL, NULL, NULL);
	h->in_batch = false;
	h->n_held = 0;
	/* series made in the batch are gone with it, and so are the counts */
	series_cache_clear(h);
	for (size_t i = 0; i < h->n_map; i++)
		h->map[i].kept_any = false;
}

int gw_history_commit(struct gw_history *h, char err[GW_ERR_MAX])
{
	int r = 0;

	if (!h->in_batch)
		return 0;
	r = points_write(h, err);
	if (r == 0)
		r = rollups_write(h, err);
	/* the raw counts of the series touched in the batch */
	for (size_t i = 0; i < SERIES_HASH && r == 0; i++)
		for (struct series_entry *e = h->series[i]; e && r == 0; e = e->next) {
			if (!e->pending)
				continue;
			sqlite3_bind_int64(h->st[S_SERIES_COUNT], 1, e->id);
			sqlite3_bind_int64(h->st[S_SERIES_COUNT], 2, e->pending);
			r = run(h, h->st[S_SERIES_COUNT], "cannot count points", err);
			e->pending = 0;
		}
	if (r == 0)
		r = exec(h, "COMMIT", "cannot commit a batch", err);
	if (r < 0) {
		gw_history_rollback(h);
		return r;
	}
	h->in_batch = false;
	return 0;
}

static uint32_t hash_key(const char *machine, const char *name)
{
	uint32_t x = 2166136261u;

	for (const char *p = machine; *p; p++)
		x = (x ^ (uint8_t)*p) * 16777619u;
	x = (x ^ 0xffu) * 16777619u;
	for (const char *p = name; *p; p++)
		x = (x ^ (uint8_t)*p) * 16777619u;
	return x;
}

static struct series_entry *series_find(struct gw_history *h, const char *machine,
					const char *name, uint32_t hash)
{
	const size_t ml = strlen(machine);

	for (struct series_entry *e = h->series[hash % SERIES_HASH]; e; e = e->next)
		if (strcmp(e->key, machine) == 0 && strcmp(e->key + ml + 1, name) == 0)
			return e;
	return NULL;
}

static const enum stmt roll_put[R_COUNT] = { S_MINUTE, S_HOUR };
static const enum stmt roll_get[R_COUNT] = { S_MINUTE_GET, S_HOUR_GET };
static const enum stmt roll_last[R_COUNT] = { S_MINUTE_LAST, S_HOUR_LAST };
static const int64_t roll_step[R_COUNT] = { MINUTE_MS, HOUR_MS };

/* The newest t_ms of a series in a table (INT64_MIN when it has none), by one of the
 * prepared max(t_ms) statements: a point after it cannot be a repeat, nor go into a row the
 * table already has. */
static int series_newest(struct gw_history *h, enum stmt which, int64_t id, int64_t *out,
			 const char *what, char err[GW_ERR_MAX])
{
	sqlite3_stmt *st = h->st[which];
	int rc;

	sqlite3_bind_int64(st, 1, id);
	rc = sqlite3_step(st);
	*out = rc == SQLITE_ROW && sqlite3_column_type(st, 0) != SQLITE_NULL ?
	       sqlite3_column_int64(st, 0) : INT64_MIN;
	sqlite3_reset(st);
	return rc == SQLITE_ROW || rc == SQLITE_DONE ? 0 : fail(h, rc, what, err);
}

/* The series' entry, read from the table or made there on first use. */
static int series_get(struct gw_history *h, const char *machine, const char *kind,
		      const char *name, const char *unit, struct series_entry **out,
		      char err[GW_ERR_MAX])
{
	const uint32_t hash = hash_key(machine, name);
	struct series_entry *e = series_find(h, machine, name, hash);
	sqlite3_stmt *st = h->st[S_SERIES_GET];
	const size_t ml = strlen(machine), nl = strlen(name);
	int r, rc;

	if (e)
		goto found;
	if (ml >= 32 || nl >= 64 || !ml || !nl) {
		gw_errf(err, "%s: series '%s' of machine '%s': a machine name has 1-31 characters, "
			"a series name 1-63", h->path, name, machine);
		return -EINVAL;
	}
	e = calloc(1, sizeof *e + ml + nl + 2);
	if (!e)
		return -ENOMEM;
	memcpy(e->key, machine, ml + 1);
	memcpy(e->key + ml + 1, name, nl + 1);
	sqlite3_bind_text(st, 1, machine, -1, SQLITE_STATIC);
	sqlite3_bind_text(st, 2, name, -1, SQLITE_STATIC);
	rc = sqlite3_step(st);
	if (rc == SQLITE_ROW) {
		e->id = sqlite3_column_int64(st, 0);
		snprintf(e->unit, sizeof e->unit, "%s", (const char *)sqlite3_column_text(st, 1));
		sqlite3_reset(st);
		r = 0;
		for (int i = 0; i < R_COUNT && r == 0; i++)
			r = series_newest(h, roll_last[i], e->id, &e->roll[i].last,
					  "cannot read a rollup", err);
		if (r == 0)
			r = series_newest(h, S_POINT_LAST, e->id, &e->raw_last,
					  "cannot read the points", err);
		if (r < 0) {
			free(e);
			return r;
		}
	} else {
		sqlite3_reset(st);
		if (rc != SQLITE_DONE) {
			free(e);
			return fail(h, rc, "cannot read the series", err);
		}
		sqlite3_stmt *add = h->st[S_SERIES_ADD];

		sqlite3_bind_text(add, 1, machine, -1, SQLITE_STATIC);
		sqlite3_bind_text(add, 2, name, -1, SQLITE_STATIC);
		sqlite3_bind_text(add, 3, unit, -1, SQLITE_STATIC);
		sqlite3_bind_text(add, 4, kind, -1, SQLITE_STATIC);
		r = run(h, add, "cannot add a series", err);
		if (r < 0) {
			free(e);
			return r;
		}
		e->id = sqlite3_last_insert_rowid(h->db);
		snprintf(e->unit, sizeof e->unit, "%s", unit);
		for (int i = 0; i < R_COUNT; i++)
			e->roll[i].last = INT64_MIN;     /* a new series has no rows */
		e->raw_last = INT64_MIN;
	}
	e->next = h->series[hash % SERIES_HASH];
	h->series[hash % SERIES_HASH] = e;
found:
	if (unit[0] && strcmp(e->unit, unit) != 0) {
		sqlite3_bind_int64(h->st[S_SERIES_UNIT], 1, e->id);
		sqlite3_bind_text(h->st[S_SERIES_UNIT], 2, unit, -1, SQLITE_STATIC);
		r = run(h, h->st[S_SERIES_UNIT], "cannot update a unit", err);
		if (r < 0)
			return r;
		snprintf(e->unit, sizeof e->unit, "%s", unit);
	}
	*out = e;
	return 0;
}

static int64_t floor_to(int64_t t, int64_t step)
{
	const int64_t q = t / step;

	return (q - (t % step < 0)) * step;
}

/* A rollup row's six values into parameters b + 1 .. b + 6 of st */
static void rollup_bind(sqlite3_stmt *st, int b, int64_t id, const struct rollup *ro)
{
	sqlite3_bind_int64(st, b + 1, id);
	sqlite3_bind_int64(st, b + 2, ro->t);
	sqlite3_bind_double(st, b + 3, ro->vmin);
	sqlite3_bind_double(st, b + 4, ro->vmax);
	sqlite3_bind_double(st, b + 5, ro->vsum);
	sqlite3_bind_int64(st, b + 6, ro->n);
}

/* A rollup row is in the table as kept */
static void rollup_written(struct rollup *ro)
{
	ro->dirty = false;
	if (ro->t > ro->last)
		ro->last = ro->t;
}

/* Write the rollup row as kept, when it changed. */
static int rollup_write(struct gw_history *h, int which, struct series_entry *e,
			char err[GW_ERR_MAX])
{
	struct rollup *ro = &e->roll[which];
	sqlite3_stmt *st = h->st[roll_put[which]];
	int r;

	if (!ro->valid || !ro->dirty)
		return 0;
	rollup_bind(st, 0, e->id, ro);
	r = run(h, st, "cannot update a rollup", err);
	if (r < 0)
		return r;
	rollup_written(ro);
	return 0;
}

/* A point into the rollup row of its minute (hour): the row kept before written out, the
 * one of t read from the table when it may be there. */
static int rollup_add(struct gw_history *h, int which, struct series_entry *e, int64_t t_ms,
		      double v, char err[GW_ERR_MAX])
{
	struct rollup *ro = &e->roll[which];
	const int64_t t = floor_to(t_ms, roll_step[which]);
	int r;

	if (!ro->valid || ro->t != t) {
		r = rollup_write(h, which, e, err);
		if (r < 0)
			return r;
		ro->valid = false;
		ro->t = t;
		ro->n = 0;
		if (t <= ro->last) {
			sqlite3_stmt *st = h->st[roll_get[which]];
			int rc;

			sqlite3_bind_int64(st, 1, e->id);
			sqlite3_bind_int64(st, 2, t);
			rc = sqlite3_step(st);
			if (rc == SQLITE_ROW) {
				ro->vmin = sqlite3_column_double(st, 0);
				ro->vmax = sqlite3_column_double(st, 1);
				ro->vsum = sqlite3_column_double(st, 2);
				ro->n = sqlite3_column_int64(st, 3);
			}
			sqlite3_reset(st);
			if (rc != SQLITE_ROW && rc != SQLITE_DONE)
				return fail(h, rc, "cannot read a rollup", err);
		}
		ro->valid = true;
	}
	/* as SQL's min() and max() of the upsert per point did: a tie goes to the new value in
	 * min(), to the old one in max() */
	if (ro->n == 0) {
		ro->vmin = ro->vmax = ro->vsum = v;
	} else {
		if (v <= ro->vmin)
			ro->vmin = v;
		if (v > ro->vmax)
			ro->vmax = v;
		ro->vsum += v;
	}
	ro->n++;
	ro->dirty = true;
	return 0;
}

/* Every rollup row changed in the batch into it (at its commit), ROLL_ROWS a statement: the
 * statement's start and end cost about as much as a row. A last statement short of rows
 * repeats its last row, which writes the same values again. */
static int rollups_write(struct gw_history *h, char err[GW_ERR_MAX])
{
	for (int k = 0; k < R_COUNT; k++) {
		sqlite3_stmt *st = h->roll_rows[k];
		struct series_entry *rows[ROLL_ROWS];
		size_t n = 0, i = 0;
		struct series_entry *e = NULL;

		for (;;) {
			/* the next entry whose row changed, or none left */
			while (!e && i < SERIES_HASH)
				e = h->series[i++];
			while (e && !(e->roll[k].valid && e->roll[k].dirty)) {
				e = e->next;
				while (!e && i < SERIES_HASH)
					e = h->series[i++];
			}
			if (e)
				rows[n++] = e;
			if (n == ROLL_ROWS || (!e && n > 1)) {
				for (size_t j = 0; j < ROLL_ROWS; j++) {
					const struct series_entry *x = rows[j < n ? j : n - 1];

					rollup_bind(st, (int)j * 6, x->id, &x->roll[k]);
				}
				const int r = run(h, st, "cannot update a rollup", err);

				if (r < 0)
					return r;
				for (size_t j = 0; j < n; j++)
					rollup_written(&rows[j]->roll[k]);
				n = 0;
			} else if (!e && n == 1) {
				const int r = rollup_write(h, k, rows[0], err);

				if (r < 0)
					return r;
				n = 0;
			}
			if (!e)
				break;
			e = e->next;
		}
	}
	return 0;
}

/* Rows the retention deleted may be rows kept: read them again when needed. */
static void rollups_forget(struct gw_history *h)
{
	for (size_t i = 0; i < SERIES_HASH; i++)
		for (struct series_entry *e = h->series[i]; e; e = e->next)
			for (int k = 0; k < R_COUNT; k++)
				e->roll[k].valid = false;
}

/* The raw rows held into the table: POINT_ROWS to a statement, the rest one by one. */
static int points_write(struct gw_history *h, char err[GW_ERR_MAX])
{
	size_t i = 0;
	int r = 0;

	for (; r == 0 && h->n_held - i >= POINT_ROWS; i += POINT_ROWS) {
		sqlite3_stmt *st = h->point_rows;

		for (int k = 0; k < POINT_ROWS; k++) {
			const struct held_point *p = &h->held[i + (size_t)k];

			sqlite3_bind_int64(st, 3 * k + 1, p->id);
			sqlite3_bind_int64(st, 3 * k + 2, p->t_ms);
			sqlite3_bind_double(st, 3 * k + 3, p->value);
		}
		r = run(h, st, "cannot add a point", err);
	}
	for (; r == 0 && i < h->n_held; i++) {
		sqlite3_stmt *st = h->st[S_POINT];

		sqlite3_bind_int64(st, 1, h->held[i].id);
		sqlite3_bind_int64(st, 2, h->held[i].t_ms);
		sqlite3_bind_double(st, 3, h->held[i].value);
		r = run(h, st, "cannot add a point", err);
	}
	h->n_held = 0;
	return r;
}

int gw_history_add_point(struct gw_history *h, const char *machine, const char *kind,
			 const char *name, const char *unit, int64_t t_ms, double value,
			 char err[GW_ERR_MAX])
{
	struct series_entry *e = NULL;
	sqlite3_stmt *st = h->st[S_POINT];
	int r;

	if (!isfinite(value))
		return 0;
	r = series_get(h, machine, kind, name, unit ? unit : "", &e, err);
	if (r < 0 || !e)
		return r < 0 ? r : -EIO;
	if (t_ms > e->raw_last) {
		/* after every raw row of its series: new, held to be written with others */
		if (h->n_held == POINTS_HELD && (r = points_write(h, err)) < 0)
			return r;
		h->held[h->n_held++] = (struct held_point){ e->id, t_ms, value };
		e->raw_last = t_ms;
	} else {
		/* maybe there already: the table says, once what is held is in it */
		r = points_write(h, err);
		if (r < 0)
			return r;
		sqlite3_bind_int64(st, 1, e->id);
		sqlite3_bind_int64(st, 2, t_ms);
		sqlite3_bind_double(st, 3, value);
		r = run(h, st, "cannot add a point", err);
		if (r < 0)
			return r;
		/* the same point again (a recording replayed twice) is not counted twice */
		if (sqlite3_changes(h->db) == 0)
			return 0;
	}
	e->pending++;
	r = rollup_add(h, R_MINUTE, e, t_ms, value, err);
	if (r == 0)
		r = rollup_add(h, R_HOUR, e, t_ms, value, err);
	if (r == 0 && t_ms > h->newest_ms)
		h->newest_ms = t_ms;
	return r;
}

int gw_history_add_message(struct gw_history *h, const char *kind, const json_t *msg,
			   const json_t *units, int64_t t_ms, size_t *points_out,
			   char err[GW_ERR_MAX])
{
	const char *machine = json_string_value(json_object_get(msg, "machine"));
	const json_t *values = json_object_get(msg, kind);
	json_t *copy;
	char *text;
	size_t points = 0;
	int r;

	if (points_out)
		*points_out = 0;
	if (!json_is_object(msg) || !machine || !machine[0] || strlen(machine) >= 32) {
		gw_errf(err, "%s: a %s message without a \"machine\" of 1-31 characters", h->path,
			kind);
		return -EINVAL;
	}
	const json_t *had = json_object_get(msg, "time_ms");

	if (json_is_integer(had) && json_integer_value(had) == (json_int_t)t_ms) {
		/* as published, the time already there */
		text = json_dumps(msg, JSON_COMPACT | JSON_REAL_PRECISION(9));
	} else if (had) {
		/* set in place where it stands */
		copy = json_deep_copy(msg);
		if (!copy)
			return -ENOMEM;
		json_object_set_new(copy, "time_ms", json_integer((json_int_t)t_ms));
		text = json_dumps(copy, JSON_COMPACT | JSON_REAL_PRECISION(9));
		json_decref(copy);
	} else {
		/* a new key goes last: the text of the message with it added before the closing
		 * brace is what setting it in a copy would dump, without the copy */
		text = json_dumps(msg, JSON_COMPACT | JSON_REAL_PRECISION(9));
		const size_t len = text ? strlen(text) : 0;
		char *more = len >= 2 && text[len - 1] == '}' ? realloc(text, len + 40) : NULL;

		if (!more) {
			free(text);
			return -ENOMEM;
		}
		text = more;
		snprintf(text + len - 1, 41, ",\"time_ms\":%lld}", (long long)t_ms);
	}
	if (!text)
		return -ENOMEM;
	sqlite3_stmt *st = h->st[S_LATEST];

	sqlite3_bind_text(st, 1, machine, -1, SQLITE_STATIC);
	sqlite3_bind_text(st, 2, kind, -1, SQLITE_STATIC);
	sqlite3_bind_int64(st, 3, t_ms);
	sqlite3_bind_text(st, 4, text, -1, SQLITE_STATIC);
	r = run(h, st, "cannot store the latest message", err);
	if (r == 0 && strcmp(kind, "alarm") == 0) {
		st = h->st[S_ALARM];
		sqlite3_bind_text(st, 1, machine, -1, SQLITE_STATIC);
		sqlite3_bind_int64(st, 2, t_ms);
		sqlite3_bind_text(st, 3, text, -1, SQLITE_STATIC);
		r = run(h, st, "cannot store an alarm", err);
	}
	free(text);
	if (r < 0)
		return r;
	if (t_ms > h->newest_ms)
		h->newest_ms = t_ms;
	if (json_is_object(values)) {
		const bool features = strcmp(kind, "features") == 0;
		const size_t kl = strlen(kind);
		char series[sizeof(((struct gw_history_series_info *)0)->name)];
		const char *name;
		json_t *v;

		json_object_foreach((json_t *)values, name, v) {
			if (!json_is_number(v))
				continue;
			const char *unit = json_string_value(json_object_get(units, name));
			const size_t nl = strlen(name);
			const char *sname = series;

			/* levels and features share names (ring_a.rms): a level's series is
			 * "levels.ring_a.rms", as the threshold rules name it; a feature's name
			 * is cut to what a series name holds */
			if (features && nl < sizeof series) {
				sname = name;
			} else if (features) {
				memcpy(series, name, sizeof series - 1);
				series[sizeof series - 1] = '\0';
			} else if (kl + 1 + nl < sizeof series) {
				memcpy(series, kind, kl);
				series[kl] = '.';
				memcpy(series + kl + 1, name, nl + 1);
			} else {
				continue;
			}
			r = gw_history_add_point(h, machine, kind, sname, unit ? unit : "", t_ms,
						 json_number_value(v), err);
			if (r < 0)
				return r;
			points++;
		}
	}
	if (points_out)
		*points_out = points;
	return 0;
}

int gw_history_add_spectrum(struct gw_history *h, const char *machine, const char *sensor,
			    int64_t t_ms, uint64_t block, double rpm, double order_step,
			    size_t n, const float *amp, char err[GW_ERR_MAX])
{
	sqlite3_stmt *st = h->st[S_SENSOR];
	int r;

	if (n == 0 || n > INT_MAX / sizeof(float) || !(order_step > 0)) {
		gw_errf(err, "%s: a spectrum of %zu bins, %g orders apart", h->path, n, order_step);
		return -EINVAL;
	}
	sqlite3_bind_text(st, 1, machine, -1, SQLITE_STATIC);
	sqlite3_bind_text(st, 2, sensor, -1, SQLITE_STATIC);
	r = run(h, st, "cannot store a sensor", err);
	if (r < 0)
		return r;
	st = h->st[S_SPECTRUM];
	sqlite3_bind_text(st, 1, machine, -1, SQLITE_STATIC);
	sqlite3_bind_text(st, 2, sensor, -1, SQLITE_STATIC);
	sqlite3_bind_int64(st, 3, t_ms);
	sqlite3_bind_int64(st, 4, (sqlite3_int64)block);
	if (isfinite(rpm))
		sqlite3_bind_double(st, 5, rpm);
	else
		sqlite3_bind_null(st, 5);
	sqlite3_bind_double(st, 6, order_step);
	sqlite3_bind_int64(st, 7, (sqlite3_int64)n);
	sqlite3_bind_blob(st, 8, amp, (int)(n * sizeof(float)), SQLITE_STATIC);
	r = run(h, st, "cannot store a spectrum", err);
	if (r == 0 && t_ms > h->newest_ms)
		h->newest_ms = t_ms;
	return r;
}

static struct map_state *map_state_for(struct gw_history *h, const char *machine)
{
	for (size_t i = 0; i < h->n_map; i++)
		if (strcmp(h->map[i].machine, machine) == 0)
			return &h->map[i];
	if (h->n_map == MAX_MAP_MACHINES)
		memmove(h->map, h->map + 1, --h->n_map * sizeof h->map[0]);
	struct map_state *m = &h->map[h->n_map++];

	memset(m, 0, sizeof *m);
	snprintf(m->machine, sizeof m->machine, "%s", machine);
	m->last_end_ms = INT64_MIN;
	return m;
}

int gw_history_add_map_row(struct gw_history *h, const char *machine, int64_t t_start_ms,
			   int64_t t_end_ms, double rpm, double order_step, size_t n,
			   const float *amp, bool *kept, char err[GW_ERR_MAX])
{
	struct map_state *m = map_state_for(h, machine);
	const int64_t span = t_end_ms - t_start_ms;
	/* the next row starts one sample after the last one ended: more than half a row apart
	 * (or backwards) is a gap or another stream */
	const int64_t slack = span / 2 > 100 ? span / 2 : 100;
	const bool contiguous = m->last_end_ms != INT64_MIN && t_start_ms >= m->last_end_ms - slack &&
				t_start_ms <= m->last_end_ms + slack;
	sqlite3_stmt *st = h->st[S_MAP];
	int r;

	if (kept)
		*kept = false;
	if (n == 0 || n > INT_MAX / sizeof(float) || !(order_step > 0)) {
		gw_errf(err, "%s: an order-map row of %zu bins, %g orders apart", h->path, n,
			order_step);
		return -EINVAL;
	}
	if (!contiguous) {
		m->stretch = h->next_stretch++;
		m->kept_any = false;
	}
	m->last_end_ms = t_end_ms;
	if (m->kept_any && isfinite(rpm) &&
	    fabs(rpm - m->kept_rpm) <= GW_HISTORY_MAP_RPM_STEP * fabs(m->kept_rpm) &&
	    t_end_ms - m->kept_ms < GW_HISTORY_MAP_KEEP_MS)
		return 0;
	sqlite3_bind_text(st, 1, machine, -1, SQLITE_STATIC);
	sqlite3_bind_int64(st, 2, t_end_ms);
	sqlite3_bind_int64(st, 3, m->stretch);
	if (isfinite(rpm))
		sqlite3_bind_double(st, 4, rpm);
	else
		sqlite3_bind_null(st, 4);
	sqlite3_bind_double(st, 5, order_step);
	sqlite3_bind_int64(st, 6, (sqlite3_int64)n);
	sqlite3_bind_blob(st, 7, amp, (int)(n * sizeof(float)), SQLITE_STATIC);
	r = run(h, st, "cannot store an order-map row", err);
	if (r < 0)
		return r;
	m->kept_any = true;
	m->kept_rpm = rpm;
	m->kept_ms = t_end_ms;
	if (t_end_ms > h->newest_ms)
		h->newest_ms = t_end_ms;
	if (kept)
		*kept = true;
	return 0;
}

/* --- retention ----------------------------------------------------------------------------- */

void gw_history_retention_default(struct gw_history_retention *r)
{
	memset(r, 0, sizeof *r);
	r->raw_ms = 7 * 86400000LL;
	r->minute_ms = 365 * 86400000LL;
	r->hour_ms = 0;
	r->spectra_ms = 30 * 86400000LL;
	r->spectra_all_ms = 3600000LL;
	r->spectra_every_ms = 600000LL;
}

/* Delete with sql (?1 the series or sensor key bound by bind, ?2 the cutoff) for every id of
 * list_sql; the count into *n, and per series into n_raw when counting points. */
static int delete_points_before(struct gw_history *h, const char *table, int64_t cutoff,
				uint64_t *n, char err[GW_ERR_MAX])
{
	char sql[160];
	sqlite3_stmt *ids, *del;
	int r = prepare(h, "SELECT id FROM series", &ids, err);

	if (r < 0)
		return r;
	snprintf(sql, sizeof sql, "DELETE FROM %s WHERE series = ?1 AND t_ms < ?2", table);
	r = prepare(h, sql, &del, err);
	if (r < 0) {
		sqlite3_finalize(ids);
		return r;
	}
	const bool raw = strcmp(table, "points") == 0;

	while (r == 0 && sqlite3_step(ids) == SQLITE_ROW) {
		const int64_t id = sqlite3_column_int64(ids, 0);

		sqlite3_bind_int64(del, 1, id);
		sqlite3_bind_int64(del, 2, cutoff);
		r = run(h, del, "cannot delete old rows", err);
		const int gone = sqlite3_changes(h->db);

		if (r == 0 && gone > 0) {
			*n += (uint64_t)gone;
			if (raw) {
				sqlite3_bind_int64(h->st[S_SERIES_COUNT], 1, id);
				sqlite3_bind_int64(h->st[S_SERIES_COUNT], 2, -gone);
				r = run(h, h->st[S_SERIES_COUNT], "cannot count points", err);
			}
		}
	}
	sqlite3_finalize(ids);
	sqlite3_finalize(del);
	return r;
}

/* sql, a DELETE FROM spectra with ?1 the machine, ?2 the sensor and ?3 (and ?4, if it has
 * one) the values a3 and a4, for every sensor that has spectra; the rows deleted added to
 * *n. */
static int delete_per_sensor(struct gw_history *h, const char *sql, int64_t a3, int64_t a4,
			     const char *what, uint64_t *n, char err[GW_ERR_MAX])
{
	sqlite3_stmt *ids, *del;
	int r = prepare(h, "SELECT machine, sensor FROM spectra_sensors", &ids, err);

	if (r < 0)
		return r;
	r = prepare(h, sql, &del, err);
	if (r < 0) {
		sqlite3_finalize(ids);
		return r;
	}
	const bool four = sqlite3_bind_parameter_count(del) >= 4;

	while (r == 0 && sqlite3_step(ids) == SQLITE_ROW) {
		sqlite3_bind_value(del, 1, sqlite3_column_value(ids, 0));
		sqlite3_bind_value(del, 2, sqlite3_column_value(ids, 1));
		sqlite3_bind_int64(del, 3, a3);
		if (four)
			sqlite3_bind_int64(del, 4, a4);
		r = run(h, del, what, err);
		if (r == 0)
			*n += (uint64_t)sqlite3_changes(h->db);
	}
	sqlite3_finalize(ids);
	sqlite3_finalize(del);
	return r;
}

static int delete_spectra_before(struct gw_history *h, int64_t cutoff, uint64_t *spectra,
				 uint64_t *map_rows, char err[GW_ERR_MAX])
{
	sqlite3_stmt *del;
	int r = delete_per_sensor(h, "DELETE FROM spectra WHERE machine = ?1 AND sensor = ?2 AND"
				  " t_ms < ?3", cutoff, 0, "cannot delete old spectra", spectra, err);

	if (r < 0)
		return r;
	r = prepare(h, "DELETE FROM ordermap WHERE t_ms < ?1", &del, err);
	if (r < 0)
		return r;
	sqlite3_bind_int64(del, 1, cutoff);
	r = run(h, del, "cannot delete old order-map rows", err);
	if (r == 0)
		*map_rows += (uint64_t)sqlite3_changes(h->db);
	sqlite3_finalize(del);
	return r;
}

static int delete_spectra_over_count(struct gw_history *h, uint64_t keep, uint64_t *n,
				     char err[GW_ERR_MAX])
{
	return delete_per_sensor(h, "DELETE FROM spectra WHERE machine = ?1 AND sensor = ?2 AND"
				 " t_ms < (SELECT t_ms FROM spectra WHERE machine = ?1 AND sensor = ?2"
				 " ORDER BY t_ms DESC LIMIT 1 OFFSET ?3)", (sqlite3_int64)keep - 1, 0,
				 "cannot delete spectra over the count", n, err);
}

/* Spectra older than cutoff thinned to the first of every span of every_ms per machine and
 * sensor, and those at an alarm's time (a change's block is the one to look at later). A
 * second pass keeps what the first kept: the spans are fixed in time. */
static int thin_spectra_before(struct gw_history *h, int64_t cutoff, int64_t every_ms,
			       uint64_t *n, char err[GW_ERR_MAX])
{
	return delete_per_sensor(h, "DELETE FROM spectra WHERE machine = ?1 AND sensor = ?2 AND"
				 " t_ms < ?3 AND id NOT IN (SELECT min(id) FROM spectra WHERE"
				 " machine = ?1 AND sensor = ?2 AND t_ms < ?3 GROUP BY t_ms / ?4)"
				 " AND t_ms NOT IN (SELECT t_ms FROM alarms WHERE machine = ?1 AND"
				 " t_ms < ?3)", cutoff, every_ms, "cannot thin old spectra", n, err);
}

/* The oldest raw measurement: a point, a spectrum or a map row; INT64_MAX when none. */
static int64_t oldest_raw(struct gw_history *h)
{
	sqlite3_stmt *ids, *q;
	int64_t oldest = INT64_MAX;
	char err[GW_ERR_MAX];

	if (prepare(h, "SELECT id FROM series", &ids, err) == 0) {
		if (prepare(h, "SELECT min(t_ms) FROM points WHERE series = ?1", &q, err) == 0) {
			while (sqlite3_step(ids) == SQLITE_ROW) {
				sqlite3_bind_int64(q, 1, sqlite3_column_int64(ids, 0));
				if (sqlite3_step(q) == SQLITE_ROW &&
				    sqlite3_column_type(q, 0) != SQLITE_NULL &&
				    sqlite3_column_int64(q, 0) < oldest)
					oldest = sqlite3_column_int64(q, 0);
				sqlite3_reset(q);
			}
			sqlite3_finalize(q);
		}
		sqlite3_finalize(ids);
	}
	if (prepare(h, "SELECT machine, sensor FROM spectra_sensors", &ids, err) == 0) {
		if (prepare(h, "SELECT min(t_ms) FROM spectra WHERE machine = ?1 AND sensor = ?2",
			    &q, err) == 0) {
			while (sqlite3_step(ids) == SQLITE_ROW) {
				sqlite3_bind_value(q, 1, sqlite3_column_value(ids, 0));
				sqlite3_bind_value(q, 2, sqlite3_column_value(ids, 1));
				if (sqlite3_step(q) == SQLITE_ROW &&
				    sqlite3_column_type(q, 0) != SQLITE_NULL &&
				    sqlite3_column_int64(q, 0) < oldest)
					oldest = sqlite3_column_int64(q, 0);
				sqlite3_reset(q);
			}
			sqlite3_finalize(q);
		}
		sqlite3_finalize(ids);
	}
	const int64_t m = query_int(h, "SELECT min(t_ms) FROM ordermap", INT64_MAX);

	return m < oldest ? m : oldest;
}

static int delete_rollups_before(struct gw_history *h, const char *table, int64_t cutoff,
				 uint64_t *n, char err[GW_ERR_MAX])
{
	return delete_points_before(h, table, cutoff, n, err);
}

int gw_history_retain(struct gw_history *h, const struct gw_history_retention *ret,
		      int64_t now_ms, struct gw_history_retain_stats *st, char err[GW_ERR_MAX])
{
	struct gw_history_retain_stats s = { 0 };
	int r;

	if (!now_ms)
		now_ms = h->newest_ms;
	if (h->in_batch && (r = gw_history_commit(h, err)) < 0)
		return r;
	r = gw_history_begin(h, err);
	if (r < 0)
		return r;
	if (ret->raw_ms > 0)
		r = delete_points_before(h, "points", now_ms - ret->raw_ms, &s.points, err);
	if (r == 0 && ret->minute_ms > 0)
		r = delete_rollups_before(h, "minute", now_ms - ret->minute_ms, &s.minutes, err);
	if (r == 0 && ret->hour_ms > 0)
		r = delete_rollups_before(h, "hour", now_ms - ret->hour_ms, &s.hours, err);
	if (s.minutes || s.hours)
		rollups_forget(h);
	if (r == 0 && ret->spectra_ms > 0)
		r = delete_spectra_before(h, now_ms - ret->spectra_ms, &s.spectra, &s.map_rows, err);
	if (r == 0 && ret->spectra_count > 0)
		r = delete_spectra_over_count(h, ret->spectra_count, &s.spectra, err);
	if (r == 0 && ret->spectra_every_ms > 0)
		r = thin_spectra_before(h, now_ms - ret->spectra_all_ms, ret->spectra_every_ms,
					&s.spectra, err);
	/* the size bound: the oldest raw data goes first, an hour at a time, until the pages in
	 * use fit; rollups and alarms are what is left of the past and stay */
	while (r == 0 && ret->max_bytes && gw_history_used_bytes(h) > ret->max_bytes) {
		const int64_t oldest = oldest_raw(h);

		if (oldest == INT64_MAX) {
			s.over_size = true;
			break;
		}
		const int64_t cut = oldest + SIZE_CHUNK_MS;

		r = delete_points_before(h, "points", cut, &s.size_points, err);
		if (r == 0)
			r = delete_spectra_before(h, cut, &s.size_spectra, &s.size_map_rows, err);
	}
	if (r < 0) {
		gw_history_rollback(h);
		return r;
	}
	r = gw_history_commit(h, err);
	if (r < 0)
		return r;
	/* give the freed pages back to the file system (a full disk gets its space back) */
	if (s.points + s.minutes + s.hours + s.spectra + s.map_rows + s.size_points +
	    s.size_spectra + s.size_map_rows)
		sqlite3_exec(h->db, "PRAGMA incremental_vacuum", NULL, NULL, NULL);
	if (st) {
		st->points += s.points;
		st->minutes += s.minutes;
		st->hours += s.hours;
		st->spectra += s.spectra;
		st->map_rows += s.map_rows;
		st->size_points += s.size_points;
		st->size_spectra += s.size_spectra;
		st->size_map_rows += s.size_map_rows;
		st->over_size = s.over_size;
	}
	return 0;
}

/* --- reading ------------------------------------------------------------------------------- */

static void text_into(char *dst, size_t size, const unsigned char *src)
{
	snprintf(dst, size, "%s", src ? (const char *)src : "");
}

static int64_t first_or_last(struct gw_history *h, const char *table, int64_t id, bool last)
{
	char sql[128];
	sqlite3_stmt *st;
	int64_t v = last ? INT64_MIN : INT64_MAX;

	snprintf(sql, sizeof sql, "SELECT %s(t_ms) FROM %s WHERE series = ?1", last ? "max" : "min",
		 table);
	if (sqlite3_prepare_v2(h->db, sql, -1, &st, NULL) != SQLITE_OK)
		return v;
	sqlite3_bind_int64(st, 1, id);
	if (sqlite3_step(st) == SQLITE_ROW && sqlite3_column_type(st, 0) != SQLITE_NULL)
		v = sqlite3_column_int64(st, 0);
	sqlite3_finalize(st);
	return v;
}

int gw_history_series(struct gw_history *h, const char *machine, gw_history_series_fn fn,
		      void *user, char err[GW_ERR_MAX])
{
	sqlite3_stmt *st;
	int r = prepare(h, "SELECT id, machine, name, unit, kind, n_raw FROM series"
			" WHERE ?1 IS NULL OR machine = ?1 ORDER BY machine, kind, name", &st, err);
	int rc;

	if (r < 0)
		return r;
	if (machine)
		sqlite3_bind_text(st, 1, machine, -1, SQLITE_STATIC);
	while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
		struct gw_history_series_info s;
		const int64_t id = sqlite3_column_int64(st, 0);
		const char *tables[] = { "points", "minute", "hour" };

		memset(&s, 0, sizeof s);
		text_into(s.machine, sizeof s.machine, sqlite3_column_text(st, 1));
		text_into(s.name, sizeof s.name, sqlite3_column_text(st, 2));
		text_into(s.unit, sizeof s.unit, sqlite3_column_text(st, 3));
		text_into(s.kind, sizeof s.kind, sqlite3_column_text(st, 4));
		s.count = (uint64_t)sqlite3_column_int64(st, 5);
		static const int64_t steps[] = { 1, MINUTE_MS, HOUR_MS };

		/* the first raw point, unless a rollup reaches back before its minute (hour):
		 * raw rows that retention took */
		s.first_ms = INT64_MAX;
		s.last_ms = INT64_MIN;
		for (size_t i = 0; i < 3; i++) {
			const int64_t a = first_or_last(h, tables[i], id, false);

			if (a != INT64_MAX && (s.first_ms == INT64_MAX || a < floor_to(s.first_ms, steps[i])))
				s.first_ms = a;
		}
		/* the last raw point; a rollup's start only when no raw point is left */
		for (size_t i = 0; i < 3 && s.last_ms == INT64_MIN; i++)
			s.last_ms = first_or_last(h, tables[i], id, true);
		if (s.first_ms == INT64_MAX)
			continue; /* a series whose rows all went */
		r = fn(&s, user);
		if (r)
			break;
	}
	if (rc != SQLITE_ROW && rc != SQLITE_DONE)
		r = fail(h, rc, "cannot read the series", err);
	sqlite3_finalize(st);
	return r;
}

static int series_id(struct gw_history *h, const char *machine, const char *name, int64_t *id,
		     char err[GW_ERR_MAX])
{
	sqlite3_stmt *st;
	int r = prepare(h, "SELECT id, machine FROM series WHERE (?1 IS NULL OR machine = ?1) AND"
			" name = ?2 ORDER BY machine", &st, err);

	if (r < 0)
		return r;
	if (machine)
		sqlite3_bind_text(st, 1, machine, -1, SQLITE_STATIC);
	sqlite3_bind_text(st, 2, name, -1, SQLITE_STATIC);
	if (sqlite3_step(st) == SQLITE_ROW) {
		*id = sqlite3_column_int64(st, 0);
	} else {
		gw_errf(err, "%s: no series '%s'%s%s (gearwatch history series lists them)", h->path,
			name, machine ? " of machine " : "", machine ? machine : "");
		r = -ENOENT;
	}
	sqlite3_finalize(st);
	return r;
}

/* Whether table has a row of series id starting in [from, to). */
static bool has_rows(struct gw_history *h, const char *table, int64_t id, int64_t from, int64_t to)
{
	char sql[128];
	sqlite3_stmt *st;
	bool yes = false;

	if (from >= to)
		return false;
	snprintf(sql, sizeof sql, "SELECT 1 FROM %s WHERE series = ?1 AND t_ms >= ?2 AND t_ms < ?3"
		 " LIMIT 1", table);
	if (sqlite3_prepare_v2(h->db, sql, -1, &st, NULL) != SQLITE_OK)
		return false;
	sqlite3_bind_int64(st, 1, id);
	sqlite3_bind_int64(st, 2, from);
	sqlite3_bind_int64(st, 3, to);
	yes = sqlite3_step(st) == SQLITE_ROW;
	sqlite3_finalize(st);
	return yes;
}

int gw_history_trend(struct gw_history *h, const char *machine, const char *name,
		     int64_t from_ms, int64_t to_ms, size_t points,
		     struct gw_history_point *out, size_t *n_out, char err[GW_ERR_MAX])
{
	static const char *const tables[] = { "points", "minute", "hour" };
	static const int64_t steps[] = { 1, MINUTE_MS, HOUR_MS };
	int64_t id;
	sqlite3_stmt *st;
	int r, rc, level;

	*n_out = 0;
	if (points == 0 || from_ms >= to_ms || points > (size_t)INT32_MAX ||
	    (to_ms > 0 && from_ms < 0 && to_ms - INT64_MAX > from_ms)) {
		gw_errf(err, "%s: a trend needs from < to and at least one point (from %lld, to "
			"%lld, %zu points)", h->path, (long long)from_ms, (long long)to_ms, points);
		return -EINVAL;
	}
	r = series_id(h, machine, name, &id, err);
	if (r < 0)
		return r;
	const int64_t span = to_ms - from_ms;
	const int64_t width = span / (int64_t)points + (span % (int64_t)points != 0);

	/* the finest level the bucket width allows, then coarser while the finer one has lost
	 * (to retention) what the coarser still holds at the start of the range */
	level = width >= HOUR_MS ? 2 : width >= MINUTE_MS ? 1 : 0;
	while (level < 2) {
		const int64_t first = first_or_last(h, tables[level], id, false);
		const int64_t before = first == INT64_MAX ? to_ms : first;
		bool coarser = false;

		for (int c = level + 1; c <= 2 && !coarser; c++)
			coarser = has_rows(h, tables[c], id, floor_to(from_ms, steps[c]),
					   floor_to(before, steps[c]));
		if (!coarser)
			break;
		level++;
	}
	char sql[300];

	/* rows in time order (the primary key's), summed into buckets here: no sort */
	if (level == 0)
		snprintf(sql, sizeof sql, "SELECT t_ms, value, value, value, 1 FROM points WHERE"
			 " series = ?1 AND t_ms >= ?2 AND t_ms < ?3 ORDER BY t_ms");
	else
		snprintf(sql, sizeof sql, "SELECT max(t_ms, ?2), vmin, vmax, vsum, n FROM %s WHERE"
			 " series = ?1 AND t_ms > ?2 - %lld AND t_ms < ?3 ORDER BY t_ms",
			 tables[level], (long long)steps[level]);
	r = prepare(h, sql, &st, err);
	if (r < 0)
		return r;
	sqlite3_bind_int64(st, 1, id);
	sqlite3_bind_int64(st, 2, from_ms);
	sqlite3_bind_int64(st, 3, to_ms);
	int64_t bucket = -1;
	double sum = 0;
	struct gw_history_point *p = NULL;

	while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
		const int64_t b = (sqlite3_column_int64(st, 0) - from_ms) / width;
		const double lo = sqlite3_column_double(st, 1), hi = sqlite3_column_double(st, 2);
		const int64_t cnt = sqlite3_column_int64(st, 4);

		if (!p || b != bucket) {
			if (p)
				p->mean = sum / (double)p->n;
			if (*n_out == points)
				break;
			p = &out[(*n_out)++];
			bucket = b;
			p->t_ms = from_ms + b * width;
			p->min = lo;
			p->max = hi;
			p->n = 0;
			sum = 0;
		}
		if (lo < p->min)
			p->min = lo;
		if (hi > p->max)
			p->max = hi;
		sum += sqlite3_column_double(st, 3);
		p->n += (uint64_t)cnt;
	}
	if (p)
		p->mean = sum / (double)p->n;
	if (rc != SQLITE_ROW && rc != SQLITE_DONE)
		r = fail(h, rc, "cannot read the trend", err);
	sqlite3_finalize(st);
	return r;
}

static int json_rows(struct gw_history *h, sqlite3_stmt *st, gw_history_json_fn fn, void *user,
		     char err[GW_ERR_MAX])
{
	int r = 0, rc;

	while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
		json_error_t jerr;
		json_t *m = json_loads((const char *)sqlite3_column_text(st, 0), 0, &jerr);

		if (!m)
			continue; /* never written so: skip rather than stop the page */
		r = fn(m, user);
		json_decref(m);
		if (r)
			break;
	}
	if (!r && rc != SQLITE_ROW && rc != SQLITE_DONE)
		r = fail(h, rc, "cannot read the messages", err);
	sqlite3_finalize(st);
	return r;
}

int gw_history_alarms(struct gw_history *h, const char *machine, int64_t from_ms, int64_t to_ms,
		      size_t limit, gw_history_json_fn fn, void *user, char err[GW_ERR_MAX])
{
	sqlite3_stmt *st;
	int r = prepare(h, "SELECT msg FROM alarms WHERE t_ms >= ?2 AND t_ms < ?3 AND"
			" (?1 IS NULL OR machine = ?1) ORDER BY t_ms DESC, id DESC LIMIT ?4", &st, err);

	if (r < 0)
		return r;
	if (machine)
		sqlite3_bind_text(st, 1, machine, -1, SQLITE_STATIC);
	sqlite3_bind_int64(st, 2, from_ms);
	sqlite3_bind_int64(st, 3, to_ms);
	sqlite3_bind_int64(st, 4, limit > INT64_MAX ? INT64_MAX : (sqlite3_int64)limit);
	return json_rows(h, st, fn, user, err);
}

int gw_history_latest(struct gw_history *h, const char *machine, const char *kind,
		      gw_history_json_fn fn, void *user, char err[GW_ERR_MAX])
{
	sqlite3_stmt *st;
	int r = prepare(h, "SELECT msg FROM latest WHERE kind = ?2 AND (?1 IS NULL OR machine = ?1)"
			" ORDER BY machine", &st, err);

	if (r < 0)
		return r;
	if (machine)
		sqlite3_bind_text(st, 1, machine, -1, SQLITE_STATIC);
	sqlite3_bind_text(st, 2, kind, -1, SQLITE_STATIC);
	return json_rows(h, st, fn, user, err);
}

static int keep_amp(struct gw_history *h, const void *blob, int bytes, size_t n,
		    char err[GW_ERR_MAX])
{
	if (bytes < 0 || (size_t)bytes != n * sizeof(float)) {
		gw_errf(err, "%s: a stored spectrum of %d bytes for %zu bins", h->path, bytes, n);
		return -EBADMSG;
	}
	if (n > h->amp_cap) {
		float *a = realloc(h->amp, n * sizeof *a);

		if (!a)
			return -ENOMEM;
		h->amp = a;
		h->amp_cap = n;
	}
	memcpy(h->amp, blob, n * sizeof(float));
	return 0;
}

int gw_history_spectrum(struct gw_history *h, const char *machine, const char *sensor,
			int64_t at_ms, struct gw_history_spectrum *out, char err[GW_ERR_MAX])
{
	char m[32] = "", s[32] = "";
	sqlite3_stmt *st;
	int r;

	/* the machine and sensor meant: the first accelerometer of the first machine */
	r = prepare(h, "SELECT machine, sensor FROM spectra_sensors WHERE (?1 IS NULL OR machine = ?1)"
		    " AND (?2 IS NULL OR sensor = ?2) ORDER BY machine, accel LIMIT 1", &st, err);
	if (r < 0)
		return r;
	if (machine)
		sqlite3_bind_text(st, 1, machine, -1, SQLITE_STATIC);
	if (sensor)
		sqlite3_bind_text(st, 2, sensor, -1, SQLITE_STATIC);
	if (sqlite3_step(st) == SQLITE_ROW) {
		text_into(m, sizeof m, sqlite3_column_text(st, 0));
		text_into(s, sizeof s, sqlite3_column_text(st, 1));
	}
	sqlite3_finalize(st);
	if (!m[0])
		goto none;
	/* the nearest: the last at or before at_ms against the first after it */
	r = prepare(h, "SELECT t_ms, block, rpm, order_step, n, amp, abs(t_ms - ?3) AS d FROM"
		    " (SELECT * FROM (SELECT * FROM spectra WHERE machine = ?1 AND sensor = ?2 AND"
		    " t_ms <= ?3 ORDER BY t_ms DESC LIMIT 1) UNION ALL SELECT * FROM (SELECT * FROM"
		    " spectra WHERE machine = ?1 AND sensor = ?2 AND t_ms > ?3 ORDER BY t_ms LIMIT 1))"
		    " ORDER BY d, t_ms DESC LIMIT 1", &st, err);
	if (r < 0)
		return r;
	sqlite3_bind_text(st, 1, m, -1, SQLITE_STATIC);
	sqlite3_bind_text(st, 2, s, -1, SQLITE_STATIC);
	sqlite3_bind_int64(st, 3, at_ms);
	if (sqlite3_step(st) != SQLITE_ROW) {
		sqlite3_finalize(st);
		goto none;
	}
	memset(out, 0, sizeof *out);
	out->t_ms = sqlite3_column_int64(st, 0);
	snprintf(out->machine, sizeof out->machine, "%s", m);
	snprintf(out->sensor, sizeof out->sensor, "%s", s);
	out->block = (uint64_t)sqlite3_column_int64(st, 1);
	out->rpm = sqlite3_column_type(st, 2) == SQLITE_NULL ? NAN : sqlite3_column_double(st, 2);
	out->order_step = sqlite3_column_double(st, 3);
	out->n = (size_t)sqlite3_column_int64(st, 4);
	r = keep_amp(h, sqlite3_column_blob(st, 5), sqlite3_column_bytes(st, 5), out->n, err);
	out->amp = h->amp;
	sqlite3_finalize(st);
	return r;
none:
	gw_errf(err, "%s: no spectrum%s%s%s%s", h->path, machine ? " of machine " : "",
		machine ? machine : "", sensor ? " for sensor " : "", sensor ? sensor : "");
	return -ENOENT;
}

int gw_history_ordermap(struct gw_history *h, const char *machine, int64_t at_ms,
			gw_history_map_fn fn, void *user, char err[GW_ERR_MAX])
{
	sqlite3_stmt *st;
	char m[32] = "";
	int64_t stretch = -1;
	int r, rc;

	/* the stretches before at_ms, newest first, with their speed range */
	r = prepare(h, "SELECT machine, stretch, min(rpm), max(rpm) FROM ordermap WHERE"
		    " (?1 IS NULL OR machine = ?1) AND t_ms <= ?2 GROUP BY machine, stretch"
		    " ORDER BY max(t_ms) DESC", &st, err);
	if (r < 0)
		return r;
	if (machine)
		sqlite3_bind_text(st, 1, machine, -1, SQLITE_STATIC);
	sqlite3_bind_int64(st, 2, at_ms);
	while (sqlite3_step(st) == SQLITE_ROW) {
		const double lo = sqlite3_column_double(st, 2), hi = sqlite3_column_double(st, 3);

		if (lo > 0 && hi - lo > GW_HISTORY_SWEEP * lo) {
			text_into(m, sizeof m, sqlite3_column_text(st, 0));
			stretch = sqlite3_column_int64(st, 1);
			break;
		}
	}
	sqlite3_finalize(st);
	if (stretch < 0) {
		gw_errf(err, "%s: no speed sweep (a stretch whose speed moved by more than %.0f %%) "
			"in the order map%s%s", h->path, GW_HISTORY_SWEEP * 100,
			machine ? " of machine " : "", machine ? machine : "");
		return -ENOENT;
	}
	r = prepare(h, "SELECT t_ms, rpm, order_step, n, amp FROM ordermap WHERE machine = ?1 AND"
		    " stretch = ?2 AND t_ms <= ?3 ORDER BY t_ms", &st, err);
	if (r < 0)
		return r;
	sqlite3_bind_text(st, 1, m, -1, SQLITE_STATIC);
	sqlite3_bind_int64(st, 2, stretch);
	sqlite3_bind_int64(st, 3, at_ms);
	while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
		struct gw_history_map_row row = {
			.t_ms = sqlite3_column_int64(st, 0),
			.rpm = sqlite3_column_double(st, 1),
			.order_step = sqlite3_column_double(st, 2),
			.n = (size_t)sqlite3_column_int64(st, 3),
		};

		r = keep_amp(h, sqlite3_column_blob(st, 4), sqlite3_column_bytes(st, 4), row.n, err);
		if (r < 0)
			break;
		row.amp = h->amp;
		r = fn(&row, user);
		if (r)
			break;
	}
	if (!r && rc != SQLITE_ROW && rc != SQLITE_DONE)
		r = fail(h, rc, "cannot read the order map", err);
	sqlite3_finalize(st);
	return r;
}

int gw_history_spectra_list(struct gw_history *h, const char *machine,
			    gw_history_spectra_fn fn, void *user, char err[GW_ERR_MAX])
{
	sqlite3_stmt *st;
	int r = prepare(h, "SELECT s.machine, s.sensor, (SELECT count(*) FROM spectra x WHERE"
			" x.machine = s.machine AND x.sensor = s.sensor), (SELECT min(t_ms) FROM"
			" spectra x WHERE x.machine = s.machine AND x.sensor = s.sensor), (SELECT"
			" max(t_ms) FROM spectra x WHERE x.machine = s.machine AND x.sensor ="
			" s.sensor) FROM spectra_sensors s WHERE ?1 IS NULL OR s.machine = ?1"
			" ORDER BY s.machine, s.accel", &st, err);
	int rc;

	if (r < 0)
		return r;
	if (machine)
		sqlite3_bind_text(st, 1, machine, -1, SQLITE_STATIC);
	while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
		const uint64_t count = (uint64_t)sqlite3_column_int64(st, 2);

		if (!count)
			continue;
		r = fn((const char *)sqlite3_column_text(st, 0), (const char *)sqlite3_column_text(st, 1),
		       count, sqlite3_column_int64(st, 3), sqlite3_column_int64(st, 4), user);
		if (r)
			break;
	}
	if (!r && rc != SQLITE_ROW && rc != SQLITE_DONE)
		r = fail(h, rc, "cannot read the spectra", err);
	sqlite3_finalize(st);
	return r;
}
