/* gearwatch bridge: the PostgreSQL historian (libpq).
 *
 * Tables (gearwatch bridge --init-db; docs/fleet.md shows them whole): gearwatch_levels,
 * gearwatch_level_values (one row per sensor of a levels message), gearwatch_features,
 * gearwatch_alarms. Each row names its message by (machine, run_id, seq) and the time, which
 * is a function of the message too: the primary key is (machine, run_id, seq, time) (with
 * sensor for level values) rather than without time because TimescaleDB wants the
 * partitioning column in every unique index. Rows go in as multi-row INSERTs with ON CONFLICT
 * DO NOTHING, one transaction per batch of up to [postgres] batch_rows spool records, after
 * which the spool's cursor moves: a batch cut off by a lost connection is sent again, and
 * what had been committed already collides with its own key instead of being duplicated.
 * Status messages are not stored (the MQTT status topic and the daemon's journal have them). */
#include <errno.h>
#include <jansson.h>
#include <libpq-fe.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "bridge.h"
#include "cli.h"

#define PARAMS_MAX 30000
#define COLS_MAX 12

static const char schema_sql[] =
	"CREATE TABLE IF NOT EXISTS gearwatch_levels (\n"
	"  machine text NOT NULL, site text NOT NULL, run_id bigint NOT NULL, seq bigint NOT NULL,\n"
	"  time timestamptz NOT NULL, rpm double precision, operating_state text,\n"
	"  alarm_state text, message jsonb NOT NULL,\n"
	"  PRIMARY KEY (machine, run_id, seq, time));\n"
	"CREATE TABLE IF NOT EXISTS gearwatch_level_values (\n"
	"  machine text NOT NULL, site text NOT NULL, run_id bigint NOT NULL, seq bigint NOT NULL,\n"
	"  time timestamptz NOT NULL, sensor text NOT NULL, rms double precision,\n"
	"  peak double precision, crest double precision, kurtosis double precision,\n"
	"  velocity_rms double precision,\n"
	"  PRIMARY KEY (machine, run_id, seq, sensor, time));\n"
	"CREATE TABLE IF NOT EXISTS gearwatch_features (\n"
	"  machine text NOT NULL, site text NOT NULL, run_id bigint NOT NULL, seq bigint NOT NULL,\n"
	"  time timestamptz NOT NULL, block integer, rpm double precision,\n"
	"  rpm_min double precision, rpm_max double precision, alarm_state text,\n"
	"  message jsonb NOT NULL,\n"
	"  PRIMARY KEY (machine, run_id, seq, time));\n"
	"CREATE TABLE IF NOT EXISTS gearwatch_alarms (\n"
	"  machine text NOT NULL, site text NOT NULL, run_id bigint NOT NULL, seq bigint NOT NULL,\n"
	"  time timestamptz NOT NULL, state text, previous text, change boolean,\n"
	"  rules_state text, diagnosis_state text, message jsonb NOT NULL,\n"
	"  PRIMARY KEY (machine, run_id, seq, time));\n"
	"CREATE INDEX IF NOT EXISTS gearwatch_levels_time ON gearwatch_levels (machine, time DESC);\n"
	"CREATE INDEX IF NOT EXISTS gearwatch_level_values_time ON gearwatch_level_values (machine, sensor, time DESC);\n"
	"CREATE INDEX IF NOT EXISTS gearwatch_features_time ON gearwatch_features (machine, time DESC);\n"
	"CREATE INDEX IF NOT EXISTS gearwatch_alarms_time ON gearwatch_alarms (machine, time DESC);\n";

static const char *const tables[] = { "gearwatch_levels", "gearwatch_level_values",
				      "gearwatch_features", "gearwatch_alarms" };

/* A connection with a connect timeout unless conninfo names one (its own keywords win). */
static PGconn *connect_db(const char *conninfo)
{
	const char *keys[] = { "connect_timeout", "application_name", "dbname", NULL };
	const char *vals[] = { "10", "gearwatch-bridge", conninfo, NULL };

	return PQconnectdbParams(keys, vals, 1);
}

static int exec_ok(PGconn *c, const char *sql, char *err, size_t size)
{
	PGresult *r = PQexec(c, sql);
	const ExecStatusType st = PQresultStatus(r);
	int rc = 0;

	if (st != PGRES_COMMAND_OK && st != PGRES_TUPLES_OK) {
		snprintf(err, size, "%s", PQresultErrorMessage(r));
		err[strcspn(err, "\n")] = '\0';
		rc = -EIO;
	}
	PQclear(r);
	return rc;
}

int gw_bridge_pg_init_db(const struct gw_config *cfg)
{
	char err[512];
	PGconn *c;
	PGresult *r;
	int st = GW_EXIT_FAILURE;
	bool timescale;

	if (!cfg->postgres.conninfo[0]) {
		fprintf(stderr, "%s: --init-db: %s has no [postgres] conninfo\n", GW_BRIDGE_WHO,
			cfg->path);
		return GW_EXIT_FAILURE;
	}
	c = connect_db(cfg->postgres.conninfo);
	if (PQstatus(c) != CONNECTION_OK) {
		fprintf(stderr, "%s: cannot connect to PostgreSQL ([postgres] conninfo): %s",
			GW_BRIDGE_WHO, PQerrorMessage(c));
		goto out;
	}
	if (exec_ok(c, "SET client_min_messages = warning", err, sizeof err) < 0 ||
	    exec_ok(c, schema_sql, err, sizeof err) < 0) {
		fprintf(stderr, "%s: --init-db: %s\n", GW_BRIDGE_WHO, err);
		goto out;
	}
	r = PQexec(c, "SELECT 1 FROM pg_available_extensions WHERE name = 'timescaledb'");
	timescale = PQresultStatus(r) == PGRES_TUPLES_OK && PQntuples(r) == 1;
	PQclear(r);
	if (timescale) {
		if (exec_ok(c, "CREATE EXTENSION IF NOT EXISTS timescaledb", err, sizeof err) < 0) {
			fprintf(stderr, "%s: --init-db: TimescaleDB is available but: %s\n",
				GW_BRIDGE_WHO, err);
			goto out;
		}
		for (size_t i = 0; i < sizeof tables / sizeof tables[0]; i++) {
			char sql[256];

			snprintf(sql, sizeof sql, "SELECT create_hypertable('%s', 'time', "
				 "if_not_exists => TRUE, migrate_data => TRUE)", tables[i]);
			if (exec_ok(c, sql, err, sizeof err) < 0) {
				fprintf(stderr, "%s: --init-db: %s: %s\n", GW_BRIDGE_WHO, tables[i], err);
				goto out;
			}
		}
	}
	printf("%s: tables gearwatch_levels, gearwatch_level_values, gearwatch_features, "
	       "gearwatch_alarms ready in database %s%s\n", GW_BRIDGE_WHO, PQdb(c),
	       timescale ? " (TimescaleDB hypertables)" : " (plain tables; no TimescaleDB)");
	st = GW_EXIT_OK;
out:
	PQfinish(c);
	return st;
}

/* A multi-row INSERT being built: text parameters, NULL for SQL NULL. */
struct insert {
	char *sql;
	size_t sql_len, sql_cap;
	char **vals;                  /* owned copies */
	int n;                        /* parameters so far */
	long rows;
};

struct pg {
	struct gw_bridge *b;
	PGconn *c;
	double backoff, next_attempt;
	int reader;
	uint8_t *buf;
	struct insert ins[4];
	char last_error[256];
	long inserted;
};

/* Column casts of each table's row, in order ("" for text). */
static const char *const casts[4][COLS_MAX] = {
	{ "", "", "::bigint", "::bigint", "T", "::float8", "", "", "::jsonb" },
	{ "", "", "::bigint", "::bigint", "T", "", "::float8", "::float8", "::float8", "::float8", "::float8" },
	{ "", "", "::bigint", "::bigint", "T", "::int", "::float8", "::float8", "::float8", "", "::jsonb" },
	{ "", "", "::bigint", "::bigint", "T", "", "", "::boolean", "", "", "::jsonb" },
};
static const int ncols[4] = { 9, 11, 11, 11 };
static const char *const heads[4] = {
	"INSERT INTO gearwatch_levels (machine, site, run_id, seq, time, rpm, operating_state, "
	"alarm_state, message) VALUES ",
	"INSERT INTO gearwatch_level_values (machine, site, run_id, seq, time, sensor, rms, peak, "
	"crest, kurtosis, velocity_rms) VALUES ",
	"INSERT INTO gearwatch_features (machine, site, run_id, seq, time, block, rpm, rpm_min, "
	"rpm_max, alarm_state, message) VALUES ",
	"INSERT INTO gearwatch_alarms (machine, site, run_id, seq, time, state, previous, change, "
	"rules_state, diagnosis_state, message) VALUES ",
};

static int sql_add(struct insert *in, const char *s)
{
	const size_t n = strlen(s);

	if (in->sql_len + n + 1 > in->sql_cap) {
		size_t cap = in->sql_cap ? in->sql_cap : 4096;

		while (cap < in->sql_len + n + 1)
			cap *= 2;
		char *ns = realloc(in->sql, cap);

		if (!ns)
			return -ENOMEM;
		in->sql = ns;
		in->sql_cap = cap;
	}
	memcpy(in->sql + in->sql_len, s, n + 1);
	in->sql_len += n;
	return 0;
}

static void insert_reset(struct insert *in)
{
	for (int i = 0; i < in->n; i++)
		free(in->vals[i]);
	in->n = 0;
	in->rows = 0;
	in->sql_len = 0;
	if (in->sql)
		in->sql[0] = '\0';
}

/* One row of ncols values (NULL = SQL NULL) of table t. */
static int insert_row(struct insert *in, int t, char *const *v)
{
	char piece[64];

	if (!in->vals && !(in->vals = calloc(PARAMS_MAX + COLS_MAX, sizeof *in->vals)))
		return -ENOMEM;
	if (in->rows == 0 && sql_add(in, heads[t]) < 0)
		return -ENOMEM;
	if (sql_add(in, in->rows ? ",(" : "(") < 0)
		return -ENOMEM;
	for (int k = 0; k < ncols[t]; k++) {
		const int p = in->n + 1;

		if (casts[t][k][0] == 'T')
			snprintf(piece, sizeof piece, "%sto_timestamp($%d::float8 / 1000)", k ? "," : "", p);
		else
			snprintf(piece, sizeof piece, "%s$%d%s", k ? "," : "", p, casts[t][k]);
		if (sql_add(in, piece) < 0)
			return -ENOMEM;
		in->vals[in->n++] = v[k] ? strdup(v[k]) : NULL;
	}
	in->rows++;
	return sql_add(in, ")");
}

static int insert_send(struct pg *g, struct insert *in, char *err, size_t size)
{
	PGresult *r;
	int rc = 0;

	if (!in->rows)
		return 0;
	if (sql_add(in, " ON CONFLICT DO NOTHING") < 0)
		return -ENOMEM;
	r = PQexecParams(g->c, in->sql, in->n, NULL, (const char *const *)in->vals, NULL, NULL, 0);
	if (PQresultStatus(r) != PGRES_COMMAND_OK) {
		snprintf(err, size, "%s", PQresultErrorMessage(r));
		err[strcspn(err, "\n")] = '\0';
		rc = -EIO;
	} else {
		g->inserted += strtol(PQcmdTuples(r), NULL, 10);
	}
	PQclear(r);
	insert_reset(in);
	return rc;
}

static char *num(json_t *v, char *buf, size_t size)
{
	if (json_is_integer(v))
		snprintf(buf, size, "%lld", (long long)json_integer_value(v));
	else if (json_is_real(v))
		snprintf(buf, size, "%.17g", json_real_value(v));
	else
		return NULL;
	return buf;
}

static char *str(json_t *v)
{
	return (char *)json_string_value(v);
}

/* The rows of one record into the pending INSERTs (sent when one would grow too large). */
static int add_record(struct pg *g, const struct gw_bridge_rec *r, char *err, size_t size)
{
	char run[24], seq[24], t[24], a[32] = "", bb[32] = "", c[32] = "", d[32] = "", e[32] = "",
	     f[32] = "";
	json_error_t jerr;
	json_t *m = json_loadb(r->json, r->json_len, 0, &jerr);
	char *json = NULL;
	int rc = 0;

	if (!json_is_object(m))
		goto out;   /* checked on the way in: cannot happen but for a damaged spool */
	snprintf(run, sizeof run, "%lld", (long long)r->run_id);
	snprintf(seq, sizeof seq, "%lld", (long long)r->seq);
	snprintf(t, sizeof t, "%lld", (long long)r->time_ms);
	json = strndup(r->json, r->json_len);
	if (!json) {
		rc = -ENOMEM;
		goto out;
	}

	char *mach = (char *)r->machine, *site = g->b->site;

	if (r->kind == GW_TOPIC_LEVELS) {
		char *v[] = { mach, site, run, seq, t, num(json_object_get(m, "rpm"), a, sizeof a),
			      str(json_object_get(m, "operating_state")),
			      str(json_object_get(m, "alarm_state")), json };
		json_t *lv = json_object_get(m, "levels");
		/* sensors in the order the message names them, each with its five levels */
		char sensors[16][64];
		int ns = 0;

		rc = insert_row(&g->ins[0], 0, v);
		for (void *it = json_object_iter(lv); it && rc == 0; it = json_object_iter_next(lv, it)) {
			const char *key = json_object_iter_key(it), *dot = strrchr(key, '.');
			int s;

			if (!dot || dot == key || (size_t)(dot - key) >= sizeof sensors[0])
				continue;
			for (s = 0; s < ns; s++)
				if (strncmp(sensors[s], key, (size_t)(dot - key)) == 0 &&
				    sensors[s][dot - key] == '\0')
					break;
			if (s < ns || ns == 16)
				continue;
			snprintf(sensors[ns], sizeof sensors[0], "%.*s", (int)(dot - key), key);
			ns++;

			char k[sizeof sensors[0] + 16];
			const char *names[] = { "rms", "peak", "crest", "kurtosis", "velocity_rms" };
			char *bufs[] = { bb, c, d, e, f };
			char *vals[5];

			for (int i = 0; i < 5; i++) {
				snprintf(k, sizeof k, "%.63s.%s", sensors[s], names[i]);
				vals[i] = num(json_object_get(lv, k), bufs[i], sizeof bb);
			}
			char *row[] = { mach, site, run, seq, t, sensors[s], vals[0], vals[1], vals[2],
					vals[3], vals[4] };

			rc = insert_row(&g->ins[1], 1, row);
		}
	} else if (r->kind == GW_TOPIC_FEATURES) {
		json_t *rpm = json_object_get(m, "rpm");
		char *v[] = { mach, site, run, seq, t,
			      num(json_object_get(json_object_get(m, "block"), "index"), a, sizeof a),
			      num(json_object_get(rpm, "mean"), bb, sizeof bb),
			      num(json_object_get(rpm, "min"), c, sizeof c),
			      num(json_object_get(rpm, "max"), d, sizeof d),
			      str(json_object_get(m, "alarm_state")), json };

		rc = insert_row(&g->ins[2], 2, v);
	} else if (r->kind == GW_TOPIC_ALARM) {
		json_t *ch = json_object_get(m, "change");
		char *v[] = { mach, site, run, seq, t, str(json_object_get(m, "state")),
			      str(json_object_get(m, "previous")),
			      json_is_boolean(ch) ? (json_is_true(ch) ? "true" : "false") : NULL,
			      str(json_object_get(m, "rules_state")),
			      str(json_object_get(m, "diagnosis_state")), json };

		rc = insert_row(&g->ins[3], 3, v);
	}
	if (rc == -ENOMEM)
		snprintf(err, size, "out of memory");
out:
	free(json);
	json_decref(m);
	return rc;
}

static void pg_error(struct pg *g, const char *msg)
{
	if (strcmp(msg, g->last_error) != 0)
		gw_bridge_log("PostgreSQL: %s", msg);
	snprintf(g->last_error, sizeof g->last_error, "%s", msg);
	pthread_mutex_lock(&g->b->lock);
	struct gw_bridge_sink_stats *s = &g->b->sink[GW_BRIDGE_PG];

	snprintf(s->last_error, sizeof s->last_error, "%s", msg);
	s->failures++;
	pthread_mutex_unlock(&g->b->lock);
}

static void retry_later(struct pg *g)
{
	const double d = gw_bridge_backoff(&g->backoff);

	g->next_attempt = gw_bridge_now_s() + d;
	if (g->c)
		PQfinish(g->c);
	g->c = NULL;
	gw_spool_rewind(g->b->spool, (size_t)g->reader);
	pthread_mutex_lock(&g->b->lock);
	g->b->sink[GW_BRIDGE_PG].connected = false;
	g->b->sink[GW_BRIDGE_PG].backoff_s = d;
	pthread_mutex_unlock(&g->b->lock);
}

/* One batch: up to batch_rows records in one transaction. 2 for a full batch, 1 for a
 * shorter one, 0 when the spool had none, -1 on a failure (logged, to be retried). */
static int batch(struct pg *g)
{
	char err[GW_ERR_MAX], msg[600];
	uint64_t last = 0, n[GW_TOPIC_COUNT] = { 0 };
	long got = 0;
	const long max = g->b->cfg->postgres.batch_rows;

	for (; got < max; got++) {
		struct gw_spool_rec sr;
		struct gw_bridge_rec r;
		const int rc = gw_spool_next(g->b->spool, (size_t)g->reader, &sr, g->buf,
					     GW_SPOOL_RECORD_MAX, err);

		if (rc < 0) {
			pg_error(g, err);
			return -1;
		}
		if (rc == 0)
			break;
		if (!last && exec_ok(g->c, "BEGIN", msg, sizeof msg) < 0)
			goto fail;
		last = sr.id;
		if (gw_bridge_rec_decode(g->buf, sr.len, &r) < 0)
			continue;
		n[r.kind]++;
		if (add_record(g, &r, msg, sizeof msg) < 0)
			goto fail;
		for (int i = 0; i < 4; i++)
			if (g->ins[i].n + 16 * COLS_MAX > PARAMS_MAX &&
			    insert_send(g, &g->ins[i], msg, sizeof msg) < 0)
				goto fail;
	}
	if (!last)
		return 0;
	for (int i = 0; i < 4; i++)
		if (insert_send(g, &g->ins[i], msg, sizeof msg) < 0)
			goto fail;
	if (exec_ok(g->c, "COMMIT", msg, sizeof msg) < 0)
		goto fail;
	gw_spool_commit(g->b->spool, (size_t)g->reader, last);
	pthread_mutex_lock(&g->b->lock);
	for (int k = 0; k < GW_TOPIC_COUNT; k++)
		g->b->sink[GW_BRIDGE_PG].delivered[k] += n[k];
	g->b->sink[GW_BRIDGE_PG].rows = (uint64_t)g->inserted;
	pthread_mutex_unlock(&g->b->lock);
	return got == max ? 2 : 1;
fail:
	for (int i = 0; i < 4; i++)
		insert_reset(&g->ins[i]);
	if (PQstatus(g->c) != CONNECTION_OK) {
		pg_error(g, "connection lost; spooling");
	} else {
		if (strstr(msg, "does not exist"))
			strncat(msg, " (run gearwatch bridge --init-db)", sizeof msg - strlen(msg) - 1);
		pg_error(g, msg);
	}
	return -1;
}

static void wait_wake(int fd, int timeout_ms)
{
	struct pollfd p = { .fd = fd, .events = POLLIN };

	if (poll(&p, 1, timeout_ms) > 0) {
		uint64_t v;

		if (read(fd, &v, sizeof v) < 0) {
			/* woken for nothing */
		}
	}
}

void *gw_bridge_pg_thread(void *arg)
{
	struct gw_bridge *b = arg;
	struct pg *g = calloc(1, sizeof *g);
	const int wake_fd = b->wake[GW_BRIDGE_PG];
	uint64_t connections = 0;

	if (!g)
		return NULL;
	g->b = b;
	g->reader = b->reader[GW_BRIDGE_PG];
	g->buf = malloc(GW_SPOOL_RECORD_MAX);
	if (!g->buf)
		goto out;
	while (!atomic_load(&b->stop)) {
		if (!g->c) {
			const double wait = g->next_attempt - gw_bridge_now_s();

			if (wait > 0) {
				wait_wake(wake_fd, wait < 0.5 ? (int)(wait * 1000) + 1 : 500);
				continue;
			}
			if (b->verbose)
				gw_bridge_log("PostgreSQL: connecting");
			g->c = connect_db(b->cfg->postgres.conninfo);
			if (PQstatus(g->c) != CONNECTION_OK) {
				char msg[512];

				snprintf(msg, sizeof msg, "cannot connect: %s", PQerrorMessage(g->c));
				msg[strcspn(msg, "\n")] = '\0';
				pg_error(g, msg);
				retry_later(g);
				continue;
			}
			connections++;
			g->backoff = 0;
			g->last_error[0] = '\0';
			gw_bridge_log("PostgreSQL: connected to database %s%s", PQdb(g->c),
				      connections > 1 ? ", delivering the spool" : "");
			pthread_mutex_lock(&b->lock);
			b->sink[GW_BRIDGE_PG].connected = true;
			b->sink[GW_BRIDGE_PG].backoff_s = 0;
			if (connections > 1)
				b->sink[GW_BRIDGE_PG].reconnects++;
			pthread_mutex_unlock(&b->lock);
		}
		const int rc = batch(g);

		if (rc < 0) {
			retry_later(g);
			continue;
		}
		/* a full batch: straight on; otherwise gather for a moment (fewer, larger
		 * transactions) */
		if (rc == 0)
			wait_wake(wake_fd, 1000);
		else if (rc == 1)
			usleep(100000);
	}
out:
	if (g->c)
		PQfinish(g->c);
	for (int i = 0; i < 4; i++) {
		insert_reset(&g->ins[i]);
		free(g->ins[i].sql);
		free(g->ins[i].vals);
	}
	free(g->buf);
	free(g);
	return NULL;
}
