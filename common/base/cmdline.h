/* What gearwatch and gearwatchd say about a command line, in one place for both: the
 * release (GW_VERSION, from the Makefile's VERSION), the name nearest to a mistyped one, and
 * getopt_long's refusals said in full ("did you mean --size?"). */
#ifndef GW_BASE_CMDLINE_H
#define GW_BASE_CMDLINE_H

#include <getopt.h>
#include <stddef.h>

/* The release (-DGW_VERSION='"0.12.0"'); a build without it says so. */
#ifndef GW_VERSION
#define GW_VERSION "unknown"
#endif

/* Of names[0..n), the one s is the unique prefix of, else the nearest by edit distance
 * (insertions, deletions, substitutions, swapped neighbours: the slips of typing) when it is
 * close enough to be what was meant (1 edit for up to 3 characters, 2 up to 7, else 3);
 * NULL when none is. */
const char *gw_cmdline_nearest(const char *s, const char *const *names, size_t n);

/* getopt_long that says what it refuses on stderr as "WHO: ...": an unknown option names the
 * valid one nearest to it, an ambiguous abbreviation its candidates, a missing or unwanted
 * value the option; then it returns '?' (the caller adds its usage line and exits). Otherwise
 * as getopt_long (shortopts may start with '+'; no leading ':'). */
int gw_cmdline_getopt(int argc, char **argv, const char *shortopts,
		      const struct option *longopts, const char *who);

#endif
