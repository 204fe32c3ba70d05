/* gearwatchd: the condition-monitoring service (see README "gearwatchd", gearwatchd(8)). */
#include <getopt.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "service.h"

#ifndef GW_SYSCONFDIR
#define GW_SYSCONFDIR "/etc"
#endif
/* the release, from the Makefile's VERSION; a build without it says so */
#ifndef GW_VERSION
#define GW_VERSION "unknown"
#endif

static const char usage_line[] =
	"usage: gearwatchd [--config FILE] [--check-config]; see gearwatchd --help\n";

static void usage(FILE *out)
{
	fprintf(out,
		"usage: gearwatchd [--config FILE] [--check-config]\n"
		"       gearwatchd --version\n"
		"\n"
		"Planetary gearbox condition monitoring service: reads accelerometers and a tacho\n"
		"from a recording, ALSA, SocketCAN or a candump log, tracks orders, computes\n"
		"features and threshold alarms and publishes them over ZeroMQ as\n"
		"[topic, JSON] with topics alarm.MACHINE, features.MACHINE, status.MACHINE.\n"
		"\n"
		"  -c, --config FILE   configuration (default %s/gearwatch/gearwatch.conf)\n"
		"  -n, --check-config  load and check the configuration and inputs, then exit\n"
		"  -V, --version       print the version and exit\n"
		"  -h, --help          this text\n"
		"\n"
		"Signals: SIGHUP reloads the configuration (a bad one is refused and the running\n"
		"one stays), SIGTERM and SIGINT stop cleanly with exit status 0.\n"
		"Exit status: 0 stopped or input ended, 1 configuration, input or runtime error,\n"
		"2 usage.\n",
		GW_SYSCONFDIR);
}

static const struct option opts[] = {
	{ "config", required_argument, NULL, 'c' },
	{ "check-config", no_argument, NULL, 'n' },
	{ "version", no_argument, NULL, 'V' },
	{ "help", no_argument, NULL, 'h' },
	{ NULL, 0, NULL, 0 },
};

/* Optimal string alignment distance (insertions, deletions, substitutions, swapped
 * neighbours). tools/cli.c has the same for gearwatch: daemon/ may not use tools/. */
static size_t distance(const char *a, const char *b)
{
	const size_t n = strlen(a), m = strlen(b);
	size_t d[32][32];

	if (n >= 32 || m >= 32)
		return SIZE_MAX;
	for (size_t i = 0; i <= n; i++)
		d[i][0] = i;
	for (size_t j = 0; j <= m; j++)
		d[0][j] = j;
	for (size_t i = 1; i <= n; i++)
		for (size_t j = 1; j <= m; j++) {
			size_t v = d[i - 1][j - 1] + (a[i - 1] != b[j - 1]);

			if (d[i - 1][j] + 1 < v)
				v = d[i - 1][j] + 1;
			if (d[i][j - 1] + 1 < v)
				v = d[i][j - 1] + 1;
			if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] &&
			    d[i - 2][j - 2] + 1 < v)
				v = d[i - 2][j - 2] + 1;
			d[i][j] = v;
		}
	return d[n][m];
}

/* What getopt_long refused (c: '?' or ':', with ':' first in its option string), on stderr
 * with the one-line usage: the nearest option to an unknown one when it is close. */
static int bad_option(int c, char **argv)
{
	const char *arg = optind > 0 ? argv[optind - 1] : "";
	char name[32] = "";
	const struct option *near = NULL;
	size_t best = 3, n_prefix = 0;   /* up to 2 edits make a suggestion */

	if (strncmp(arg, "--", 2) == 0 && arg[2])
		snprintf(name, sizeof name, "%.*s", (int)strcspn(arg + 2, "="), arg + 2);
	for (const struct option *o = opts; name[0] && o->name; o++) {
		const size_t d = distance(name, o->name);

		n_prefix += strncmp(o->name, name, strlen(name)) == 0;
		if (d < best) {
			best = d;
			near = o;
		}
		if ((c == ':' || o->val == optopt) && strncmp(o->name, name, strlen(name)) == 0)
			near = o;
	}
	if (c == ':' && near)
		fprintf(stderr, "gearwatchd: --%s needs a value\n", near->name);
	else if (c == ':')
		fprintf(stderr, "gearwatchd: -%c needs a value\n", optopt);
	else if (optopt && name[0] && near)
		fprintf(stderr, "gearwatchd: --%s takes no value\n", near->name);
	else if (n_prefix > 1) {
		fprintf(stderr, "gearwatchd: --%s is ambiguous:", name);
		for (const struct option *o = opts; o->name; o++)
			if (strncmp(o->name, name, strlen(name)) == 0)
				fprintf(stderr, " --%s", o->name);
		fputc('\n', stderr);
	} else if (name[0] && near)
		fprintf(stderr, "gearwatchd: unknown option --%s; did you mean --%s?\n", name,
			near->name);
	else if (name[0])
		fprintf(stderr, "gearwatchd: unknown option --%s\n", name);
	else
		fprintf(stderr, "gearwatchd: unknown option -%c\n", optopt);
	fputs(usage_line, stderr);
	return 2;
}

int main(int argc, char **argv)
{
	const char *config = GW_SYSCONFDIR "/gearwatch/gearwatch.conf";
	int check = 0, c;

	opterr = 0; /* bad_option says it, with a suggestion and the usage line */
	while ((c = getopt_long(argc, argv, ":c:nVh", opts, NULL)) != -1) {
		switch (c) {
		case 'c':
			config = optarg;
			break;
		case 'n':
			check = 1;
			break;
		case 'V':
			printf("gearwatchd %s\n", GW_VERSION);
			return 0;
		case 'h':
			usage(stdout);
			return 0;
		default:
			return bad_option(c, argv);
		}
	}
	if (optind < argc) {
		fprintf(stderr, "gearwatchd: unexpected argument '%s'\n%s", argv[optind], usage_line);
		return 2;
	}
	return check ? gw_service_check_config(config) : gw_service_run(config);
}
