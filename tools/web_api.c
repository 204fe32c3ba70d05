/* gearwatch web: the JSON API (docs/dashboard.md has an example of each answer).
 *
 *   status    machines: state, rpm, operating state, since when, faults, source health;
 *             from the live stream while gearwatchd publishes, else the history's latest
 *   features  the stored series with their units
 *   trend     one series in at most `points` buckets (min, mean, max, n)
 *   alarms    alarm messages, newest first
 *   spectrum  the block order spectrum nearest a time, with the orders of the mesh harmonics
 *             and of the sun, planet and ring fault families of the configured gearbox
 *   ordermap  the rows of the last sweep (run-up or run-down) at or before a time
 *   captures  the capture files of the daemon's state directory
 *
 * The history is opened read-only on first use and again after a failure (the daemon may
 * create it after this server started); it is only ever touched from the server's thread. */
#include <dirent.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "dsp/kinematics.h"
#include "io/history.h"
#include "net/webreq.h"
#include "web.h"

#define TREND_POINTS_MAX 5000
#define ALARMS_MAX 1000
#define CAPTURES_MAX 1000
#define MAP_ROWS_MAX 600          /* rows of an order map answer (evenly thinned) */
#define MAP_BINS_MAX 1024         /* columns (bins merged by their maximum) */
#define FAMILY_HARMONICS 3
#define DUMP_FLAGS (JSON_COMPACT | JSON_REAL_PRECISION(7))

struct gw_web_api {
	const struct gw_web_opts *o;
	struct gw_web_live *live;
	struct gw_history *h;
	char err[GW_ERR_MAX];
};

int gw_web_api_new(const struct gw_web_opts *o, struct gw_web_live *live, struct gw_web_api **out,
		   char err[GW_ERR_MAX])
{
	struct gw_web_api *a = calloc(1, sizeof *a);

	if (!a) {
		gw_errf(err, "out of memory");
		return -ENOMEM;
	}
	a->o = o;
	a->live = live;
	*out = a;
	return 0;
}

void gw_web_api_free(struct gw_web_api *a)
{
	if (!a)
		return;
	gw_history_close(a->h);
	free(a);
}

/* The history, opened when needed; NULL with a->err when it cannot be. */
static struct gw_history *history(struct gw_web_api *a)
{
	if (!a->h && gw_history_open(a->o->db_path, GW_HISTORY_READ, &a->h, a->err) < 0)
		a->h = NULL;
	return a->h;
}

/* A failed query: the handle is reopened next time (the file may have been replaced). */
static void history_failed(struct gw_web_api *a)
{
	gw_history_close(a->h);
	a->h = NULL;
}

static void set_json(struct gw_web_reply *out, unsigned status, json_t *body)
{
	out->status = status;
	out->body = body ? json_dumps(body, DUMP_FLAGS) : NULL;
	json_decref(body);
	if (!out->body) {
		out->status = 500;
		out->body = gw_web_error_body("out of memory", "");
	}
}

static void set_error(struct gw_web_reply *out, unsigned status, const char *param,
		      const char *fmt, ...) __attribute__((format(printf, 4, 5)));

static void set_error(struct gw_web_reply *out, unsigned status, const char *param,
		      const char *fmt, ...)
{
	char msg[GW_ERR_MAX + 128];
	va_list ap;

	va_start(ap, fmt);
	vsnprintf(msg, sizeof msg, fmt, ap);
	va_end(ap);
	out->status = status;
	out->body = gw_web_error_body(msg, param);
}

static void set_bad(struct gw_web_reply *out, const struct gw_webreq_err *e)
{
	set_error(out, 400, e->param, "%s", e->msg);
}

static void set_unavailable(struct gw_web_api *a, struct gw_web_reply *out)
{
	set_error(out, 503, "", "history: %s", a->err);
}

/* --- collecting JSON from the history's callbacks ------------------------------------- */

static int collect(const json_t *msg, void *user)
{
	json_array_append_new(user, json_deep_copy(msg));
	return 0;
}

/* machine -> the history's latest message of kind */
static json_t *history_latest(struct gw_web_api *a, const char *kind)
{
	struct gw_history *h = history(a);
	json_t *list = json_array(), *by = json_object();
	size_t i;
	json_t *m;

	if (h && gw_history_latest(h, NULL, kind, collect, list, a->err) < 0)
		history_failed(a);
	json_array_foreach(list, i, m) {
		const char *machine = json_string_value(json_object_get(m, "machine"));

		if (machine)
			json_object_set(by, machine, m);
	}
	json_decref(list);
	return by;
}

static double num(const json_t *o, const char *key)
{
	const json_t *v = json_object_get(o, key);

	return json_is_number(v) ? json_number_value(v) : NAN;
}

/* A whole number (a time in ms, a count) as an integer: the answers keep 7 significant
 * digits of a real, which would round a time in ms to 10 s. */
static json_t *num_or_null(double v)
{
	if (!isfinite(v))
		return json_null();
	if (v == floor(v) && fabs(v) < 9007199254740992.0)
		return json_integer((json_int_t)v);
	return json_real(v);
}

/* The time the alarm state of machine last changed, from the history: the newest alarm with
 * "change" true (a repeat has it false). 0 when unknown. */
static int64_t state_since(struct gw_web_api *a, const char *machine)
{
	struct gw_history *h = history(a);
	json_t *list = json_array(), *m;
	int64_t since = 0;
	size_t i;

	if (h && gw_history_alarms(h, machine, 0, INT64_MAX, 500, collect, list, a->err) < 0)
		history_failed(a);
	json_array_foreach(list, i, m) {
		if (json_is_true(json_object_get(m, "change"))) {
			since = (int64_t)num(m, "time_ms");
			break;
		}
	}
	json_decref(list);
	return since;
}

/* The source's health as a person reads it: frames, gaps, drops, latency. */
static json_t *health(const json_t *status)
{
	const json_t *src = json_object_get(status, "source");
	const json_t *ring = json_object_get(status, "ring");
	const json_t *proc = json_object_get(status, "processing");
	const json_t *lat = json_object_get(proc, "latency_ms");
	const json_t *pub = json_object_get(status, "publish");
	json_t *o;

	if (!json_is_object(status))
		return json_null();
	o = json_pack("{s:O?,s:o,s:o,s:o,s:o,s:o,s:o,s:o,s:o,s:o,s:o}",
		      "type", json_object_get(src, "type"),
		      "rate_hz", num_or_null(num(src, "rate_hz")),
		      "frames", num_or_null(num(src, "frames")),
		      "gaps", num_or_null(num(src, "gaps")),
		      "lost_frames", num_or_null(num(src, "lost_frames")),
		      "xruns", num_or_null(num(src, "xruns")),
		      "reopens", num_or_null(num(src, "reopens")),
		      "dropped_blocks", num_or_null(num(ring, "dropped_blocks")),
		      "dropped_analysis_blocks", num_or_null(num(proc, "dropped_analysis_blocks")),
		      "latency_ms", num_or_null(num(lat, "last")),
		      "latency_max_ms", num_or_null(num(lat, "max")));
	if (o) {
		json_object_set(o, "device_lost", json_object_get(src, "device_lost") ?
				json_object_get(src, "device_lost") : json_null());
		json_object_set_new(o, "publish_errors", num_or_null(num(pub, "errors")));
	}
	return o;
}

static void api_status(struct gw_web_api *a, const struct gw_webreq *r, struct gw_web_reply *out)
{
	static const char *const allowed[] = { NULL };
	const bool live = gw_web_live_connected(a->live);
	json_t *status = live ? gw_web_live_latest(a->live, "status") : NULL;
	json_t *alarm = live ? gw_web_live_latest(a->live, "alarm") : NULL;
	json_t *levels = live ? gw_web_live_latest(a->live, "levels") : NULL;
	json_t *machines = json_array(), *names = json_object(), *root;
	struct gw_webreq_err e = { 0 };
	const char *name;
	json_t *v;
	uint64_t received, lost;

	if (gw_webreq_only(r, allowed, &e) < 0) {
		json_decref(machines);
		json_decref(names);
		set_bad(out, &e);
		return;
	}
	/* what the stream has not said (yet), the history says */
	if (!status)
		status = history_latest(a, "status");
	if (!alarm)
		alarm = history_latest(a, "alarm");
	if (!levels)
		levels = history_latest(a, "levels");
	json_object_foreach(status, name, v) {
		json_object_set_new(names, name, json_true());
	}
	json_object_foreach(alarm, name, v) {
		json_object_set_new(names, name, json_true());
	}
	json_object_foreach(levels, name, v) {
		json_object_set_new(names, name, json_true());
	}
	json_object_foreach(names, name, v) {
		const json_t *st = json_object_get(status, name), *al = json_object_get(alarm, name);
		const json_t *lv = json_object_get(levels, name);
		const json_t *diag = json_object_get(al, "diagnosis");
		const double rpm = isfinite(num(lv, "rpm")) ? num(lv, "rpm") : num(st, "rpm");
		const json_t *op = json_object_get(lv, "operating_state");
		const json_t *src = json_object_get(lv, "speed_source") ?
			json_object_get(lv, "speed_source") : json_object_get(st, "speed_source");
		const char *state = json_string_value(json_object_get(al, "state"));
		int64_t since = state_since(a, name);
		json_t *m;

		if (!state)
			state = json_string_value(json_object_get(st, "alarm_state"));
		if (!since && al && json_is_true(json_object_get(al, "change")))
			since = (int64_t)num(al, "time_ms");
		m = json_pack("{s:s,s:s?,s:O?,s:o,s:O?,s:O?,s:O?,s:o,s:o,s:O?,s:O?,s:o,s:o,s:o}",
			      "machine", name, "state", state,
			      "daemon_state", json_object_get(st, "state"),
			      "rpm", num_or_null(rpm),
			      "operating_state", op,
			      "speed_source", src,
			      "acknowledged", json_object_get(al, "acknowledged"),
			      "faults", json_object_get(al, "faults") ?
					json_deep_copy(json_object_get(al, "faults")) : json_array(),
			      "rules", json_object_get(al, "rules") ?
					json_deep_copy(json_object_get(al, "rules")) : json_array(),
			      "diagnosis_status", json_object_get(diag, "status"),
			      "diagnosis_note", json_object_get(diag, "note"),
			      "since_ms", since ? json_integer(since) : json_null(),
			      "status_time_ms", num_or_null(num(st, "time_ms")),
			      "source_health", health(st));
		if (m)
			json_array_append_new(machines, m);
	}
	/* a history that cannot be read is said, not hidden behind an empty list */
	const bool history_ok = history(a) != NULL;

	gw_web_live_counts(a->live, &received, &lost);
	root = json_pack("{s:b,s:s,s:I,s:o,s:b,s:{s:I,s:I}}", "live", live,
			 "from", live ? "stream" : "history", "now_ms", (json_int_t)gw_web_now_ms(),
			 "machines", machines, "read_only", a->o->token == NULL,
			 "stream", "received", (json_int_t)received, "lost_by_clients",
			 (json_int_t)lost);
	if (root && !history_ok)
		json_object_set_new(root, "history_error", json_string(a->err));
	json_decref(status);
	json_decref(alarm);
	json_decref(levels);
	json_decref(names);
	set_json(out, 200, root);
}

static int add_series(const struct gw_history_series_info *s, void *user)
{
	json_array_append_new(user, json_pack("{s:s,s:s,s:s,s:s,s:I,s:I,s:I}", "machine",
					      s->machine, "name", s->name, "unit", s->unit, "kind",
					      s->kind, "first_ms", (json_int_t)s->first_ms, "last_ms",
					      (json_int_t)s->last_ms, "count", (json_int_t)s->count));
	return 0;
}

static void api_features(struct gw_web_api *a, const struct gw_webreq *r,
			 struct gw_web_reply *out)
{
	static const char *const allowed[] = { "machine", NULL };
	struct gw_webreq_err e = { 0 };
	char machine[GW_MACHINE_NAME_MAX + 1] = "";
	struct gw_history *h;
	json_t *list;

	if (gw_webreq_only(r, allowed, &e) < 0 ||
	    gw_webreq_name(r, "machine", "", machine, sizeof machine, &e) < 0) {
		set_bad(out, &e);
		return;
	}
	h = history(a);
	if (!h) {
		set_unavailable(a, out);
		return;
	}
	list = json_array();
	if (gw_history_series(h, machine[0] ? machine : NULL, add_series, list, a->err) < 0) {
		json_decref(list);
		set_unavailable(a, out);
		history_failed(a);
		return;
	}
	set_json(out, 200, json_pack("{s:o}", "features", list));
}

/* The machine a request means: its parameter, else the configured one when the history has
 * it, else the first the history has. */
struct first_machine {
	char name[32];
	bool configured_seen;
	const char *configured;
};

static int note_machine(const struct gw_history_series_info *s, void *user)
{
	struct first_machine *f = user;

	if (!f->name[0])
		snprintf(f->name, sizeof f->name, "%s", s->machine);
	if (strcmp(s->machine, f->configured) == 0)
		f->configured_seen = true;
	return 0;
}

static int machine_of(struct gw_web_api *a, const struct gw_webreq *r, char *out, size_t size,
		      struct gw_webreq_err *e)
{
	struct first_machine f = { .configured = a->o->cfg->daemon.machine };
	struct gw_history *h;

	if (gw_webreq_name(r, "machine", "", out, size, e) < 0)
		return -EINVAL;
	if (out[0])
		return 0;
	h = history(a);
	if (h && gw_history_series(h, NULL, note_machine, &f, a->err) < 0)
		history_failed(a);
	snprintf(out, size, "%s", f.configured_seen || !f.name[0] ? f.configured : f.name);
	return 0;
}

struct unit_of { const char *machine, *name; char unit[16]; bool found; };

static int find_unit(const struct gw_history_series_info *s, void *user)
{
	struct unit_of *u = user;

	if (strcmp(s->name, u->name) == 0) {
		snprintf(u->unit, sizeof u->unit, "%s", s->unit);
		u->found = true;
		return 1;
	}
	return 0;
}

static void api_trend(struct gw_web_api *a, const struct gw_webreq *r, struct gw_web_reply *out)
{
	static const char *const allowed[] = { "feature", "machine", "from", "to", "points", NULL };
	const int64_t now = gw_web_now_ms();
	struct gw_webreq_err e = { 0 };
	char feature[64], machine[GW_MACHINE_NAME_MAX + 1];
	struct gw_history_point *pts;
	struct unit_of u = { 0 };
	struct gw_history *h;
	int64_t from, to;
	uint64_t points;
	size_t n = 0;
	json_t *list;
	int rc;

	if (gw_webreq_only(r, allowed, &e) < 0 ||
	    gw_webreq_name(r, "feature", NULL, feature, sizeof feature, &e) < 0 ||
	    machine_of(a, r, machine, sizeof machine, &e) < 0 ||
	    gw_webreq_time(r, "to", now, now, &to, &e) < 0 ||
	    gw_webreq_time(r, "from", now, to - 86400000, &from, &e) < 0 ||
	    gw_webreq_uint(r, "points", 1, TREND_POINTS_MAX, 500, &points, &e) < 0) {
		set_bad(out, &e);
		return;
	}
	if (from >= to) {
		set_error(out, 400, "from", "parameter 'from' (%lld) must be before 'to' (%lld)",
			  (long long)from, (long long)to);
		return;
	}
	h = history(a);
	if (!h) {
		set_unavailable(a, out);
		return;
	}
	pts = calloc(points, sizeof *pts);
	if (!pts) {
		set_error(out, 500, "", "out of memory");
		return;
	}
	rc = gw_history_trend(h, machine, feature, from, to, points, pts, &n, a->err);
	if (rc == -ENOENT) {
		free(pts);
		set_error(out, 404, "feature", "no series '%s' of machine '%s' in the history; "
			  "/api/features lists them", feature, machine);
		return;
	}
	if (rc < 0) {
		free(pts);
		history_failed(a);
		set_unavailable(a, out);
		return;
	}
	u.machine = machine;
	u.name = feature;
	if (gw_history_series(h, machine, find_unit, &u, a->err) < 0)
		history_failed(a);
	list = json_array();
	for (size_t i = 0; i < n; i++)
		json_array_append_new(list, json_pack("[I,f,f,f,I]", (json_int_t)pts[i].t_ms,
						      pts[i].min, pts[i].mean, pts[i].max,
						      (json_int_t)pts[i].n));
	free(pts);
	set_json(out, 200, json_pack("{s:s,s:s,s:s,s:I,s:I,s:I,s:I,s:o}", "machine", machine,
				     "feature", feature, "unit", u.unit, "from_ms",
				     (json_int_t)from, "to_ms", (json_int_t)to,
				     "bucket_ms", (json_int_t)((to - from + (int64_t)points - 1) /
							       (int64_t)points),
				     "points_max", (json_int_t)points, "points", list));
}

static void api_alarms(struct gw_web_api *a, const struct gw_webreq *r, struct gw_web_reply *out)
{
	static const char *const allowed[] = { "machine", "from", "to", "limit", NULL };
	const int64_t now = gw_web_now_ms();
	struct gw_webreq_err e = { 0 };
	char machine[GW_MACHINE_NAME_MAX + 1];
	struct gw_history *h;
	int64_t from, to;
	uint64_t limit;
	json_t *list;

	if (gw_webreq_only(r, allowed, &e) < 0 ||
	    gw_webreq_name(r, "machine", "", machine, sizeof machine, &e) < 0 ||
	    gw_webreq_time(r, "to", now, INT64_MAX, &to, &e) < 0 ||
	    gw_webreq_time(r, "from", now, 0, &from, &e) < 0 ||
	    gw_webreq_uint(r, "limit", 1, ALARMS_MAX, 100, &limit, &e) < 0) {
		set_bad(out, &e);
		return;
	}
	if (from >= to) {
		set_error(out, 400, "from", "parameter 'from' (%lld) must be before 'to' (%lld)",
			  (long long)from, (long long)to);
		return;
	}
	h = history(a);
	if (!h) {
		set_unavailable(a, out);
		return;
	}
	list = json_array();
	if (gw_history_alarms(h, machine[0] ? machine : NULL, from, to, limit, collect, list,
			      a->err) < 0) {
		json_decref(list);
		history_failed(a);
		set_unavailable(a, out);
		return;
	}
	set_json(out, 200, json_pack("{s:o}", "alarms", list));
}

/* The orders (of the analysis' reference shaft) of what a ring sensor sees of the configured
 * gearbox: mesh harmonics, and the fault families, each fault order with its harmonics. */
static json_t *markers(const struct gw_config *cfg, double rpm)
{
	struct gw_kinematics k;
	const enum gw_shaft ref = cfg->analysis.reference;
	double per_input;
	json_t *gmf, *fam;

	if (gw_kin_compute(&cfg->gearbox, (isfinite(rpm) && rpm > 0 ? rpm : 60) / 60, &k) < 0)
		return json_null();
	/* orders of the input are divided by the reference's speed in input orders */
	per_input = ref == GW_SHAFT_CARRIER ? fabs(k.orders_input.carrier) : 1;
	if (!(per_input > 0))
		return json_null();
	gmf = json_array();
	for (int m = 1; m <= cfg->analysis.mesh_harmonics; m++)
		json_array_append_new(gmf, json_pack("{s:i,s:f}", "harmonic", m, "order",
						     m * k.orders_input.mesh / per_input));
	fam = json_array();
	const struct { const char *name; double order; } f[] = {
		{ "sun", k.orders_input.sun_fault }, { "planet", k.orders_input.planet_fault },
		{ "ring", k.orders_input.ring_fault }, { "planet_pass", k.orders_input.planet_pass },
	};

	for (size_t i = 0; i < sizeof f / sizeof f[0]; i++) {
		json_t *h = json_array();

		for (int n = 1; n <= FAMILY_HARMONICS; n++)
			json_array_append_new(h, json_real(n * f[i].order / per_input));
		json_array_append_new(fam, json_pack("{s:s,s:f,s:o}", "family", f[i].name,
						     "order", f[i].order / per_input,
						     "harmonics", h));
	}
	return json_pack("{s:s,s:f,s:f,s:o,s:o}", "reference",
			 ref == GW_SHAFT_CARRIER ? "carrier" : "input", "rpm",
			 isfinite(rpm) ? rpm : 0, "mesh_hz", k.mesh_hz, "gmf", gmf, "families", fam);
}

static void api_spectrum(struct gw_web_api *a, const struct gw_webreq *r,
			 struct gw_web_reply *out)
{
	static const char *const allowed[] = { "machine", "sensor", "at", NULL };
	struct gw_webreq_err e = { 0 };
	char machine[GW_MACHINE_NAME_MAX + 1], sensor[32];
	struct gw_history_spectrum sp;
	struct gw_history *h;
	json_t *amp;
	int64_t at;
	int rc;

	if (gw_webreq_only(r, allowed, &e) < 0 ||
	    machine_of(a, r, machine, sizeof machine, &e) < 0 ||
	    gw_webreq_name(r, "sensor", "", sensor, sizeof sensor, &e) < 0 ||
	    gw_webreq_time(r, "at", gw_web_now_ms(), INT64_MAX, &at, &e) < 0) {
		set_bad(out, &e);
		return;
	}
	h = history(a);
	if (!h) {
		set_unavailable(a, out);
		return;
	}
	rc = gw_history_spectrum(h, machine, sensor[0] ? sensor : NULL, at, &sp, a->err);
	if (rc == -ENOENT) {
		set_error(out, 404, sensor[0] ? "sensor" : "machine", "no spectrum of machine '%s'%s%s "
			  "in the history", machine, sensor[0] ? " sensor " : "", sensor);
		return;
	}
	if (rc < 0) {
		history_failed(a);
		set_unavailable(a, out);
		return;
	}
	amp = json_array();
	for (size_t i = 0; i < sp.n; i++)
		json_array_append_new(amp, json_real(sp.amp[i]));
	set_json(out, 200, json_pack("{s:I,s:s,s:s,s:I,s:f,s:f,s:s,s:o,s:o}", "t_ms",
				     (json_int_t)sp.t_ms, "machine", sp.machine, "sensor", sp.sensor,
				     "block", (json_int_t)sp.block, "rpm", sp.rpm, "order_step",
				     sp.order_step, "unit", "m/s^2", "amp", amp,
				     "markers", markers(a->o->cfg, sp.rpm)));
}

struct map_rows {
	json_t *rows;
	size_t n;
};

/* Bins merged by their maximum into at most MAP_BINS_MAX columns: a line stays visible. */
static int add_map_row(const struct gw_history_map_row *row, void *user)
{
	struct map_rows *m = user;
	const size_t merge = (row->n + MAP_BINS_MAX - 1) / MAP_BINS_MAX ?
			     (row->n + MAP_BINS_MAX - 1) / MAP_BINS_MAX : 1;
	json_t *amp = json_array();

	for (size_t i = 0; i < row->n; i += merge) {
		float best = 0;

		for (size_t j = i; j < i + merge && j < row->n; j++)
			if (row->amp[j] > best)
				best = row->amp[j];
		json_array_append_new(amp, json_real(best));
	}
	json_array_append_new(m->rows, json_pack("{s:I,s:f,s:f,s:o}", "t_ms", (json_int_t)row->t_ms,
						 "rpm", row->rpm, "order_step",
						 row->order_step * (double)merge, "amp", amp));
	m->n++;
	return 0;
}

static void api_ordermap(struct gw_web_api *a, const struct gw_webreq *r,
			 struct gw_web_reply *out)
{
	static const char *const allowed[] = { "machine", "at", NULL };
	struct gw_webreq_err e = { 0 };
	char machine[GW_MACHINE_NAME_MAX + 1];
	struct map_rows m = { 0 };
	struct gw_history *h;
	json_t *thin;
	int64_t at;
	int rc;

	if (gw_webreq_only(r, allowed, &e) < 0 ||
	    machine_of(a, r, machine, sizeof machine, &e) < 0 ||
	    gw_webreq_time(r, "at", gw_web_now_ms(), INT64_MAX, &at, &e) < 0) {
		set_bad(out, &e);
		return;
	}
	h = history(a);
	if (!h) {
		set_unavailable(a, out);
		return;
	}
	m.rows = json_array();
	rc = gw_history_ordermap(h, machine, at, add_map_row, &m, a->err);
	if (rc == -ENOENT) {
		json_decref(m.rows);
		set_error(out, 404, "at", "no sweep (a run-up or run-down of more than 10 %%) of "
			  "machine '%s' in the history up to then", machine);
		return;
	}
	if (rc < 0) {
		json_decref(m.rows);
		history_failed(a);
		set_unavailable(a, out);
		return;
	}
	/* a long sweep: every k-th row, so that the page gets a picture, not megabytes */
	thin = json_array();
	for (size_t i = 0; i < m.n; i++)
		if (m.n <= MAP_ROWS_MAX || i * MAP_ROWS_MAX / m.n != (i + 1) * MAP_ROWS_MAX / m.n ||
		    i + 1 == m.n)
			json_array_append(thin, json_array_get(m.rows, i));
	json_decref(m.rows);
	set_json(out, 200, json_pack("{s:s,s:s,s:o,s:o}", "machine", machine, "unit", "m/s^2",
				     "rows", thin, "markers",
				     markers(a->o->cfg, NAN)));
}

static int by_name_desc(const void *x, const void *y)
{
	const json_t *a = *(json_t *const *)x, *b = *(json_t *const *)y;

	return -strcmp(json_string_value(json_object_get(a, "name")),
		       json_string_value(json_object_get(b, "name")));
}

static void api_captures(struct gw_web_api *a, const struct gw_webreq *r,
			 struct gw_web_reply *out)
{
	static const char *const allowed[] = { NULL };
	struct gw_webreq_err e = { 0 };
	json_t **items = NULL, *list;
	size_t n = 0;
	struct dirent *d;
	DIR *dir;

	if (gw_webreq_only(r, allowed, &e) < 0) {
		set_bad(out, &e);
		return;
	}
	dir = opendir(a->o->state_dir);
	if (!dir) {
		set_error(out, 503, "", "%s: %s", a->o->state_dir, strerror(errno));
		return;
	}
	items = calloc(CAPTURES_MAX, sizeof(json_t *));
	while (items && (d = readdir(dir)) && n < CAPTURES_MAX) {
		char path[4400];
		struct stat st;

		if (!gw_webreq_capture_name_ok(d->d_name))
			continue;
		snprintf(path, sizeof path, "%s/%s", a->o->state_dir, d->d_name);
		if (lstat(path, &st) < 0 || !S_ISREG(st.st_mode))
			continue;
		items[n++] = json_pack("{s:s,s:I,s:I,s:s}", "name", d->d_name, "bytes",
				       (json_int_t)st.st_size, "mtime_ms",
				       (json_int_t)st.st_mtim.tv_sec * 1000 +
					       st.st_mtim.tv_nsec / 1000000,
				       "kind", strstr(d->d_name, ".json") ? "sidecar" : "recording");
	}
	closedir(dir);
	if (!items) {
		set_error(out, 500, "", "out of memory");
		return;
	}
	/* the names hold the time: newest first */
	qsort(items, n, sizeof(json_t *), by_name_desc);
	list = json_array();
	for (size_t i = 0; i < n; i++) {
		char url[160];

		snprintf(url, sizeof url, "/api/captures/%s",
			 json_string_value(json_object_get(items[i], "name")));
		json_object_set_new(items[i], "url", json_string(url));
		json_array_append_new(list, items[i]);
	}
	free(items);
	set_json(out, 200, json_pack("{s:s,s:o}", "directory", a->o->state_dir, "captures", list));
}

void gw_web_api_get(struct gw_web_api *a, const char *name, const struct gw_webreq *r,
		    struct gw_web_reply *out)
{
	static const struct {
		const char *name;
		void (*fn)(struct gw_web_api *, const struct gw_webreq *, struct gw_web_reply *);
	} routes[] = {
		{ "status", api_status },     { "features", api_features },
		{ "trend", api_trend },       { "alarms", api_alarms },
		{ "spectrum", api_spectrum }, { "ordermap", api_ordermap },
		{ "captures", api_captures },
	};

	for (size_t i = 0; i < sizeof routes / sizeof routes[0]; i++)
		if (strcmp(name, routes[i].name) == 0) {
			routes[i].fn(a, r, out);
			return;
		}
	set_error(out, 404, "", "no such API: /api/%.64s; expected status, features, trend, "
		  "alarms, spectrum, ordermap, captures or ack", name);
}
