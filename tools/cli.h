/* Shared plumbing of the gearwatch subcommands: the command table, exit statuses, config
 * lookup. */
#ifndef GW_CLI_H
#define GW_CLI_H

#include <getopt.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdio.h>

#include "base/cmdline.h"
#include "conf/config.h"


/* The exit status of every command (gearwatch(1) EXIT STATUS). */
enum gw_exit {
	GW_EXIT_OK = 0,
	GW_EXIT_FAILURE = 1,     /* the work failed, or its input or configuration was refused */
	GW_EXIT_USAGE = 2,       /* a bad command line */
	GW_EXIT_UNAVAILABLE = 3, /* the daemon is not running or did not answer */
};

struct gw_command {
	const char *name;
	const char *synopsis;              /* its arguments, for the one-line usage */
	const char *summary;
	int (*run)(int argc, char **argv); /* argv[0] is the subcommand name; returns exit status */
};

/* The command being run, set by gearwatch.c before it runs it: the messages below name it
 * ("gearwatch plot: ...") and give its one-line usage. */
void gw_cli_set_command(const struct gw_command *cmd);
const char *gw_cli_who(void);

/* "usage: gearwatch NAME SYNOPSIS; see gearwatch NAME --help" on out. */
void gw_cli_usage_line(FILE *out);

/* A usage error: "gearwatch NAME: MESSAGE" and the one-line usage on stderr; returns
 * GW_EXIT_USAGE. */
__attribute__((format(printf, 1, 2))) int gw_cli_usage_error(const char *fmt, ...);

/* getopt_long with the same messages for every command: an unknown option names the valid
 * one nearest to it ("did you mean --size?"), an ambiguous abbreviation its candidates, a
 * missing or unwanted value the option, each followed by the one-line usage on stderr; then
 * it returns '?', for which the caller exits with GW_EXIT_USAGE. Otherwise as getopt_long
 * (shortopts may start with '+'; no leading ':'). */
int gw_cli_getopt(int argc, char **argv, const char *shortopts, const struct option *longopts);

/* The default configuration: the installed file if it exists, else etc/gearwatch.conf beside
 * the binary's source tree (build/../etc), else ./etc/gearwatch.conf. */
const char *gw_cli_default_config(void);

/* Whether this process can read path as a file: 0, or GW_EXIT_FAILURE after saying why not
 * in plain words, "gearwatch analyze: nosuch.wav: no such file" ("is a directory",
 * "permission denied", else the system's reason). Every command asks before it opens an
 * input (a recording, a CSV profile, a baseline, signatures, a key file), since the readers
 * say it less plainly (libsndfile: "System error") or, for a directory, not at all. Not the
 * configuration: its loader's "FILE: cannot open: ..." is the daemon's too. */
int gw_cli_check_input(const char *path);

/* Load path (or the default when NULL); print the loader's FILE:LINE message on failure.
 * Returns 0 or an exit status. */
int gw_cli_load_config(const char *path, struct gw_config *cfg);

/* Make sock a CURVE client of the daemon whose public key is in server_key (a .pub file, or
 * the daemon's .key) with the key pair in client_key (a .key file of gearwatch keygen).
 * Both NULL: plaintext, 0. One without the other: a usage error, GW_EXIT_USAGE. A file that
 * cannot be used, or a libzmq without CURVE: a message on stderr prefixed with who, and
 * GW_EXIT_FAILURE. */
int gw_cli_curve_client(void *sock, const char *server_key, const char *client_key,
			const char *who);

/* Watch sock's handshakes (libzmq gives up on a connection whose handshake failed, so a
 * client must say so rather than wait in silence): a PAIR socket of ctx to poll for
 * ZMQ_POLLIN, or NULL. gw_cli_handshake_failed reads one event and, for a failed handshake,
 * writes what the user should do into msg and returns 2 when libzmq gave up (the key was
 * refused, the mechanisms differ) or 1 when it will try again (the peer closed the
 * connection during the handshake: a wrong server key, or a daemon restarting); 0 for no
 * failure. curve: the client uses keys. */
void *gw_cli_handshake_monitor(void *ctx, void *sock);
int gw_cli_handshake_failed(void *monitor, bool curve, char *msg, size_t size);

/* Parse a finite double, the whole string; 0 or -EINVAL. */
int gw_cli_parse_double(const char *s, double *out);

/* "LO:HI" with 0 <= LO < HI into *lo, *hi; 0 or -EINVAL (the caller says what it expected). */
int gw_cli_parse_range(const char *s, double *lo, double *hi);

#endif
