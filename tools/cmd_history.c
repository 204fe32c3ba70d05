/* gearwatch history: what gearwatchd stored in its history database (common/io/history.h):
 * trends of a feature or level, alarms, a block order spectrum, the list of series. */
#include <errno.h>
#include <getopt.h>
#include <inttypes.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "base/clock.h"
#include "cli.h"
#include "commands.h"
#include "io/history.h"

static const char usage_text[] =
	"usage: gearwatch history [--db PATH | --config FILE] SUBCOMMAND [options]\n"
	"  trend NAME [--machine M] [--from T] [--to T] [--points N] [--csv|--json]\n"
	"  alarms [--machine M] [--from T] [--to T] [--limit N] [--json]\n"
	"  spectrum [--machine M] [--sensor S] [--at T] [--csv|--json]\n"
	"  series [--machine M] [--json]\n\n"
	"Read the history gearwatchd writes ([history] path: history.sqlite in the state\n"
	"directory), also while it runs. Times are of measurement, printed in UTC.\n"
	"  trend NAME     min, mean, max and count of a feature or level (ring_a.rms, rpm_mean)\n"
	"                 per bucket: the range cut into N buckets, empty ones left out\n"
	"  alarms         the alarm messages, newest first\n"
	"  spectrum       the block order spectrum nearest a time: order, amplitude (m/s^2)\n"
	"  series         what is stored: every series with its unit, raw count and time span,\n"
	"                 and the spectra per sensor\n\n"
	"  -d, --db PATH       the database (default: [history] path of the configuration)\n"
	"  -c, --config FILE   configuration, for [history] path and [state] directory\n"
	"  -m, --machine M     one machine (default: trend, spectrum the first; alarms, series all)\n"
	"  -f, --from T        start of the range (default: the series' first point; alarms: all)\n"
	"  -t, --to T          end of the range, excluded (default: after the last point)\n"
	"  -n, --points N      trend buckets, 1-100000 (default 100)\n"
	"  -l, --limit N       alarms at most (default 100)\n"
	"  -a, --at T          spectrum: the time it is nearest (default: the latest)\n"
	"  -s, --sensor S      spectrum: the accelerometer (default: the first)\n"
	"      --csv           comma-separated values with a header line\n"
	"      --json          JSON (trend, spectrum: one object; alarms, series: one a line)\n"
	"  -h, --help          this text\n"
	"T is ISO 8601 (2026-12-14T08:00:00Z; no zone: local time; a date alone: its midnight),\n"
	"now, or relative to now: -90s, -30m, -1h, -7d, -2w.\n"
	"Exit status 0, 1 when the database or what was asked for is not there, 2 for a bad\n"
	"command line.\n";

enum fmt { FMT_TEXT, FMT_CSV, FMT_JSON };

struct args {
	const char *db, *config, *machine, *sensor, *sub, *name;
	int64_t from_ms, to_ms, at_ms;
	bool has_from, has_to;
	size_t points, limit;
	enum fmt fmt;
};

/* T as the usage says into *ms; 0 or -EINVAL. */
static int parse_time(const char *s, int64_t *ms)
{
	const int64_t now = (int64_t)llround(gw_wall_now() * 1000);
	char *end;
	double v;

	if (strcmp(s, "now") == 0) {
		*ms = now;
		return 0;
	}
	if (s[0] == '-' || s[0] == '+') {
		v = strtod(s, &end);
		if (end == s + 1 || !isfinite(v) || !end[0] || end[1])
			return -EINVAL;
		static const char units[] = "smhdw";
		static const double unit_ms[] = { 1e3, 6e4, 3.6e6, 8.64e7, 6.048e8 };
		const char *u = strchr(units, end[0]);

		if (!u || fabs(v * unit_ms[u - units]) > 1e15)
			return -EINVAL;
		*ms = now + (int64_t)llround(v * unit_ms[u - units]);
		return 0;
	}
	return gw_parse_wall_time(s, ms);
}

static int parse_count(const char *opt, const char *s, size_t max, size_t *out)
{
	char *end;
	unsigned long long v;

	errno = 0;
	v = strtoull(s, &end, 10);
	if (end == s || *end || errno || s[0] == '-' || v < 1 || v > max)
		return gw_cli_usage_error("%s expects a whole number 1-%zu, got '%s'", opt, max, s);
	*out = (size_t)v;
	return -1;
}

/* An exit status, or -1 to go on. */
static int parse_args(int argc, char **argv, struct args *a)
{
	static const struct option options[] = {
		{ "db", required_argument, NULL, 'd' },
		{ "config", required_argument, NULL, 'c' },
		{ "machine", required_argument, NULL, 'm' },
		{ "from", required_argument, NULL, 'f' },
		{ "to", required_argument, NULL, 't' },
		{ "points", required_argument, NULL, 'n' },
		{ "limit", required_argument, NULL, 'l' },
		{ "at", required_argument, NULL, 'a' },
		{ "sensor", required_argument, NULL, 's' },
		{ "csv", no_argument, NULL, 'C' },
		{ "json", no_argument, NULL, 'J' },
		{ "help", no_argument, NULL, 'h' },
		{ NULL, 0, NULL, 0 },
	};
	int opt, r;

	memset(a, 0, sizeof *a);
	a->points = 100;
	a->limit = 100;
	a->at_ms = INT64_MAX;
	optind = 1;
	while ((opt = gw_cli_getopt(argc, argv, "d:c:m:f:t:n:l:a:s:h", options)) != -1) {
		switch (opt) {
		case 'd':
			a->db = optarg;
			break;
		case 'c':
			a->config = optarg;
			break;
		case 'm':
			a->machine = optarg;
			break;
		case 'f':
		case 't':
		case 'a':
			if (parse_time(optarg, opt == 'f' ? &a->from_ms : opt == 't' ? &a->to_ms : &a->at_ms) < 0)
				return gw_cli_usage_error("--%s expects a time: ISO 8601 such as "
							  "2026-12-14T08:00:00Z, now, or -1h, -7d ..., got '%s'",
							  opt == 'f' ? "from" : opt == 't' ? "to" : "at", optarg);
			a->has_from |= opt == 'f';
			a->has_to |= opt == 't';
			break;
		case 'n':
			if ((r = parse_count("--points", optarg, 100000, &a->points)) >= 0)
				return r;
			break;
		case 'l':
			if ((r = parse_count("--limit", optarg, 1000000, &a->limit)) >= 0)
				return r;
			break;
		case 's':
			a->sensor = optarg;
			break;
		case 'C':
			a->fmt = FMT_CSV;
			break;
		case 'J':
			a->fmt = FMT_JSON;
			break;
		case 'h':
			fputs(usage_text, stdout);
			return GW_EXIT_OK;
		default:
			return GW_EXIT_USAGE;
		}
	}
	if (optind >= argc)
		return gw_cli_usage_error("which history? trend NAME, alarms, spectrum or series");
	a->sub = argv[optind++];
	if (strcmp(a->sub, "trend") == 0) {
		if (optind >= argc)
			return gw_cli_usage_error("trend: which feature or level? (gearwatch history "
						  "series lists them)");
		a->name = argv[optind++];
	} else if (strcmp(a->sub, "alarms") != 0 && strcmp(a->sub, "spectrum") != 0 &&
		   strcmp(a->sub, "series") != 0) {
		return gw_cli_usage_error("unknown history '%s': trend NAME, alarms, spectrum or "
					  "series", a->sub);
	}
	if (optind < argc)
		return gw_cli_usage_error("unexpected argument '%s'", argv[optind]);
	if (a->has_from && a->has_to && a->from_ms >= a->to_ms)
		return gw_cli_usage_error("--from must be before --to");
	if (a->fmt == FMT_CSV && (!strcmp(a->sub, "alarms") || !strcmp(a->sub, "series")))
		return gw_cli_usage_error("%s: --csv is for trend and spectrum; --json for all",
					  a->sub);
	return -1;
}

static int open_db(const struct args *a, struct gw_history **h)
{
	char path[8300], err[GW_ERR_MAX];
	struct gw_config *cfg;

	if (a->db) {
		snprintf(path, sizeof path, "%s", a->db);
	} else {
		cfg = malloc(sizeof *cfg);
		if (!cfg)
			return GW_EXIT_FAILURE;
		if (gw_cli_load_config(a->config, cfg) != GW_EXIT_OK) {
			free(cfg);
			return GW_EXIT_FAILURE;
		}
		gw_config_history_path(cfg, path, sizeof path);
		if (!path[0]) {
			fprintf(stderr, "gearwatch history: %s: [history] is off (enabled = false or an "
				"empty path); give the database with --db PATH\n", cfg->path);
			free(cfg);
			return GW_EXIT_FAILURE;
		}
		free(cfg);
	}
	if (gw_history_open(path, GW_HISTORY_READ, h, err) < 0) {
		fprintf(stderr, "gearwatch history: %s\n", err);
		return GW_EXIT_FAILURE;
	}
	return GW_EXIT_OK;
}

static void iso(int64_t ms, char out[32])
{
	gw_format_wall_time((double)ms / 1000.0, out);
}

/* --- trend ---------------------------------------------------------------------------------- */

struct find {
	const char *name;
	struct gw_history_series_info s;
	bool found;
};

static int find_series(const struct gw_history_series_info *s, void *user)
{
	struct find *f = user;

	if (strcmp(s->name, f->name) != 0)
		return 0;
	f->s = *s;
	f->found = true;
	return 1;
}

static int trend(struct gw_history *h, const struct args *a)
{
	struct find f = { .name = a->name };
	struct gw_history_point *p = NULL;
	char err[GW_ERR_MAX], t[32];
	size_t n;
	int r = gw_history_series(h, a->machine, find_series, &f, err);

	if (r < 0) {
		fprintf(stderr, "gearwatch history: %s\n", err);
		return GW_EXIT_FAILURE;
	}
	if (!f.found) {
		fprintf(stderr, "gearwatch history: %s: no series '%s'%s%s (gearwatch history series "
			"lists them)\n", gw_history_path(h), a->name, a->machine ? " of machine " : "",
			a->machine ? a->machine : "");
		return GW_EXIT_FAILURE;
	}
	const int64_t from = a->has_from ? a->from_ms : f.s.first_ms;
	const int64_t to = a->has_to ? a->to_ms : f.s.last_ms + 1;

	if (from >= to) {
		fprintf(stderr, "gearwatch history: %s: '%s' has no data from %lld to %lld ms "
			"(--from must be before --to and before its last point)\n", gw_history_path(h),
			a->name, (long long)from, (long long)to);
		return GW_EXIT_FAILURE;
	}
	p = calloc(a->points, sizeof *p);
	if (!p)
		return GW_EXIT_FAILURE;
	r = gw_history_trend(h, f.s.machine, a->name, from, to, a->points, p, &n, err);
	if (r < 0) {
		fprintf(stderr, "gearwatch history: %s\n", err);
		free(p);
		return GW_EXIT_FAILURE;
	}
	if (a->fmt == FMT_JSON) {
		json_t *pts = json_array();

		for (size_t i = 0; i < n; i++) {
			iso(p[i].t_ms, t);
			json_array_append_new(pts, json_pack("{s:I,s:s,s:f,s:f,s:f,s:I}", "t_ms",
				(json_int_t)p[i].t_ms, "time", t, "min", p[i].min, "mean", p[i].mean,
				"max", p[i].max, "n", (json_int_t)p[i].n));
		}
		json_t *o = json_pack("{s:s,s:s,s:s,s:s,s:I,s:I,s:o}", "machine", f.s.machine, "name",
				      a->name, "unit", f.s.unit, "kind", f.s.kind, "from_ms",
				      (json_int_t)from, "to_ms", (json_int_t)to, "points", pts);

		json_dumpf(o, stdout, JSON_REAL_PRECISION(9));
		putchar('\n');
		json_decref(o);
	} else {
		const char *sep = a->fmt == FMT_CSV ? "," : "  ";

		if (a->fmt == FMT_CSV)
			printf("time,t_ms,min,mean,max,n\n");
		else
			printf("# %s %s (%s%s%s), %zu of %zu buckets with data\n# time%*s%smin%smean%smax%sn\n",
			       f.s.machine, a->name, f.s.kind, f.s.unit[0] ? ", " : "", f.s.unit, n,
			       a->points, 20, "", sep, sep, sep, sep);
		for (size_t i = 0; i < n; i++) {
			iso(p[i].t_ms, t);
			if (a->fmt == FMT_CSV)
				printf("%s,%" PRId64 ",%.9g,%.9g,%.9g,%" PRIu64 "\n", t, p[i].t_ms, p[i].min,
				       p[i].mean, p[i].max, p[i].n);
			else
				printf("%s  %12.6g  %12.6g  %12.6g  %8" PRIu64 "\n", t, p[i].min, p[i].mean,
				       p[i].max, p[i].n);
		}
	}
	free(p);
	return GW_EXIT_OK;
}

/* --- alarms --------------------------------------------------------------------------------- */

static int print_alarm(const json_t *m, void *user)
{
	const struct args *a = user;
	char t[32];

	if (a->fmt == FMT_JSON) {
		json_dumpf(m, stdout, JSON_COMPACT);
		putchar('\n');
		return 0;
	}
	iso((int64_t)json_integer_value(json_object_get(m, "time_ms")), t);
	const char *diag = json_string_value(json_object_get(m, "diagnosis_state"));

	printf("%s  %-10s %-6s (was %s)%s%s%s\n", t,
	       json_string_value(json_object_get(m, "machine")),
	       json_string_value(json_object_get(m, "state")),
	       json_string_value(json_object_get(m, "previous")),
	       diag ? ", diagnosis " : "", diag ? diag : "",
	       json_is_true(json_object_get(m, "change")) ? ", change" : "");
	return 0;
}

static int alarms(struct gw_history *h, const struct args *a)
{
	char err[GW_ERR_MAX];
	int r = gw_history_alarms(h, a->machine, a->has_from ? a->from_ms : INT64_MIN,
				  a->has_to ? a->to_ms : INT64_MAX, a->limit, print_alarm, (void *)a, err);

	if (r < 0) {
		fprintf(stderr, "gearwatch history: %s\n", err);
		return GW_EXIT_FAILURE;
	}
	return GW_EXIT_OK;
}

/* --- spectrum ------------------------------------------------------------------------------- */

static int spectrum(struct gw_history *h, const struct args *a)
{
	struct gw_history_spectrum s;
	char err[GW_ERR_MAX], t[32];
	int r = gw_history_spectrum(h, a->machine, a->sensor, a->at_ms, &s, err);

	if (r < 0) {
		fprintf(stderr, "gearwatch history: %s\n", err);
		return GW_EXIT_FAILURE;
	}
	iso(s.t_ms, t);
	if (a->fmt == FMT_JSON) {
		json_t *amp = json_array();

		for (size_t i = 0; i < s.n; i++)
			json_array_append_new(amp, json_real(s.amp[i]));
		json_t *o = json_pack("{s:s,s:s,s:I,s:s,s:I,s:f,s:f,s:I,s:o}", "machine", s.machine,
				      "sensor", s.sensor, "t_ms", (json_int_t)s.t_ms, "time", t,
				      "block", (json_int_t)s.block, "rpm", isfinite(s.rpm) ? s.rpm : 0,
				      "order_step", s.order_step, "n", (json_int_t)s.n, "amp", amp);

		json_dumpf(o, stdout, JSON_COMPACT | JSON_REAL_PRECISION(7));
		putchar('\n');
		json_decref(o);
		return GW_EXIT_OK;
	}
	if (a->fmt == FMT_CSV)
		printf("order,amplitude_m_s2\n");
	else
		printf("# %s %s at %s, block %" PRIu64 ", %.1f rpm, %zu bins %.6g orders apart\n"
		       "# order  amplitude_m_s2\n", s.machine, s.sensor, t, s.block, s.rpm, s.n,
		       s.order_step);
	for (size_t i = 0; i < s.n; i++)
		printf(a->fmt == FMT_CSV ? "%.6f,%.6g\n" : "%.6f  %.6g\n", (double)i * s.order_step,
		       (double)s.amp[i]);
	return GW_EXIT_OK;
}

/* --- series --------------------------------------------------------------------------------- */

static int print_series(const struct gw_history_series_info *s, void *user)
{
	const struct args *a = user;
	char f[32], l[32];

	iso(s->first_ms, f);
	iso(s->last_ms, l);
	if (a->fmt == FMT_JSON) {
		json_t *o = json_pack("{s:s,s:s,s:s,s:s,s:I,s:I,s:s,s:s,s:I}", "machine", s->machine,
				      "kind", s->kind, "name", s->name, "unit", s->unit, "first_ms",
				      (json_int_t)s->first_ms, "last_ms", (json_int_t)s->last_ms,
				      "first", f, "last", l, "count", (json_int_t)s->count);

		json_dumpf(o, stdout, JSON_COMPACT);
		putchar('\n');
		json_decref(o);
	} else {
		printf("%-10s %-9s %-32s %-6s %9" PRIu64 "  %s  %s\n", s->machine, s->kind, s->name,
		       s->unit[0] ? s->unit : "-", s->count, f, l);
	}
	return 0;
}

static int print_spectra(const char *machine, const char *sensor, uint64_t count,
			 int64_t first_ms, int64_t last_ms, void *user)
{
	const struct args *a = user;
	char f[32], l[32];

	iso(first_ms, f);
	iso(last_ms, l);
	if (a->fmt == FMT_JSON) {
		json_t *o = json_pack("{s:s,s:s,s:s,s:I,s:I,s:s,s:s,s:I}", "machine", machine,
				      "kind", "spectra", "sensor", sensor, "first_ms",
				      (json_int_t)first_ms, "last_ms", (json_int_t)last_ms, "first", f,
				      "last", l, "count", (json_int_t)count);

		json_dumpf(o, stdout, JSON_COMPACT);
		putchar('\n');
		json_decref(o);
	} else {
		printf("%-10s %-9s %-32s %-6s %9" PRIu64 "  %s  %s\n", machine, "spectra", sensor,
		       "m/s^2", count, f, l);
	}
	return 0;
}

static int series(struct gw_history *h, const struct args *a)
{
	char err[GW_ERR_MAX];

	if (a->fmt == FMT_TEXT)
		printf("# %s: %llu bytes\n# %-8s %-9s %-32s %-6s %9s  %-24s  %s\n", gw_history_path(h),
		       (unsigned long long)gw_history_file_bytes(h), "machine", "kind", "name", "unit",
		       "raw", "first", "last");
	if (gw_history_series(h, a->machine, print_series, (void *)a, err) < 0 ||
	    gw_history_spectra_list(h, a->machine, print_spectra, (void *)a, err) < 0) {
		fprintf(stderr, "gearwatch history: %s\n", err);
		return GW_EXIT_FAILURE;
	}
	return GW_EXIT_OK;
}

int gw_cmd_history(int argc, char **argv)
{
	struct gw_history *h = NULL;
	struct args a;
	int r = parse_args(argc, argv, &a);

	if (r >= 0)
		return r;
	if (!a.sub)
		return GW_EXIT_USAGE;
	r = open_db(&a, &h);
	if (r != GW_EXIT_OK)
		return r;
	if (strcmp(a.sub, "trend") == 0)
		r = trend(h, &a);
	else if (strcmp(a.sub, "alarms") == 0)
		r = alarms(h, &a);
	else if (strcmp(a.sub, "spectrum") == 0)
		r = spectrum(h, &a);
	else
		r = series(h, &a);
	gw_history_close(h);
	return r;
}
