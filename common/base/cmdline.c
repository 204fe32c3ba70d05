#include "cmdline.h"

#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#define NAME_MAX_LEN 63     /* longer words get no suggestion */
#define MAX_LONGOPTS 64

/* Optimal string alignment distance: insertions, deletions, substitutions and swaps of two
 * neighbours, the slips of typing that a suggestion should forgive. */
static size_t edit_distance(const char *a, const char *b)
{
	const size_t n = strlen(a), m = strlen(b);
	unsigned char d[NAME_MAX_LEN + 1][NAME_MAX_LEN + 1];

	if (n > NAME_MAX_LEN || m > NAME_MAX_LEN)
		return SIZE_MAX;
	for (size_t i = 0; i <= n; i++)
		d[i][0] = (unsigned char)i;
	for (size_t j = 0; j <= m; j++)
		d[0][j] = (unsigned char)j;
	for (size_t i = 1; i <= n; i++)
		for (size_t j = 1; j <= m; j++) {
			unsigned v = d[i - 1][j - 1] + (a[i - 1] != b[j - 1]);

			if (d[i - 1][j] + 1u < v)
				v = d[i - 1][j] + 1u;
			if (d[i][j - 1] + 1u < v)
				v = d[i][j - 1] + 1u;
			if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] &&
			    d[i - 2][j - 2] + 1u < v)
				v = d[i - 2][j - 2] + 1u;
			d[i][j] = (unsigned char)v;
		}
	return d[n][m];
}

const char *gw_cmdline_nearest(const char *s, const char *const *names, size_t n)
{
	const size_t len = strlen(s), max_d = len <= 3 ? 1 : len <= 7 ? 2 : 3;
	const char *prefix = NULL, *best = NULL;
	size_t n_prefix = 0, best_d = SIZE_MAX;

	if (len == 0)
		return NULL;
	for (size_t i = 0; i < n; i++) {
		const size_t d = edit_distance(s, names[i]);

		if (strncmp(names[i], s, len) == 0) {
			prefix = names[i];
			n_prefix++;
		}
		if (d < best_d) {
			best_d = d;
			best = names[i];
		}
	}
	if (n_prefix == 1 && len >= 2)
		return prefix;
	return best_d <= max_d ? best : NULL;
}

/* What getopt_long refused (c: its '?' or ':'), said on stderr. */
static void option_error(int c, char **argv, const struct option *longopts, const char *who)
{
	const char *arg = optind > 0 ? argv[optind - 1] : "";
	const bool is_long = strncmp(arg, "--", 2) == 0 && arg[2];
	const char *names[MAX_LONGOPTS] = { NULL };
	char name[NAME_MAX_LEN + 1] = "";
	size_t n = 0, n_prefix = 0;

	if (is_long)
		snprintf(name, sizeof name, "%.*s", (int)strcspn(arg + 2, "="), arg + 2);
	for (const struct option *o = longopts; o->name && n < MAX_LONGOPTS; o++)
		names[n++] = o->name;
	if (c == ':') {
		/* the option's own name, also when an abbreviation of it was typed */
		for (const struct option *o = longopts; is_long && o->name; o++)
			if (o->val == optopt && strncmp(o->name, name, strlen(name)) == 0) {
				fprintf(stderr, "%s: --%s needs a value\n", who, o->name);
				return;
			}
		fprintf(stderr, "%s: -%c needs a value\n", who, optopt);
		return;
	}
	/* glibc leaves optopt 0 for a long option it does not know or cannot tell apart */
	if (optopt == 0 && is_long) {
		const char *near = gw_cmdline_nearest(name, names, n);

		for (size_t i = 0; i < n; i++)
			n_prefix += strncmp(names[i], name, strlen(name)) == 0;
		if (n_prefix > 1) {
			fprintf(stderr, "%s: --%s is ambiguous:", who, name);
			for (size_t i = 0; i < n; i++)
				if (strncmp(names[i], name, strlen(name)) == 0)
					fprintf(stderr, " --%s", names[i]);
			fputc('\n', stderr);
		} else if (near) {
			fprintf(stderr, "%s: unknown option --%s; did you mean --%s?\n", who,
				name, near);
		} else {
			fprintf(stderr, "%s: unknown option --%s\n", who, name);
		}
		return;
	}
	if (is_long && strchr(arg, '='))
		for (const struct option *o = longopts; o->name; o++)
			if (o->has_arg == no_argument && o->val == optopt &&
			    strncmp(o->name, name, strlen(name)) == 0) {
				fprintf(stderr, "%s: --%s takes no value\n", who, o->name);
				return;
			}
	fprintf(stderr, "%s: unknown option -%c\n", who, optopt);
}

int gw_cmdline_getopt(int argc, char **argv, const char *shortopts,
		      const struct option *longopts, const char *who)
{
	const bool in_order = shortopts[0] == '+';
	char opts[128];
	int c;

	/* ':' first: getopt_long then tells a missing value (':') from an unknown option ('?'),
	 * and opterr 0 keeps its own messages, which name neither the command nor a remedy */
	snprintf(opts, sizeof opts, "%s:%s", in_order ? "+" : "", shortopts + in_order);
	opterr = 0;
	c = getopt_long(argc, argv, opts, longopts, NULL);
	if (c != '?' && c != ':')
		return c;
	option_error(c, argv, longopts, who);
	return '?';
}
