#include "cli.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zmq.h>

#include "net/zapauth.h"

#define NAME_MAX_LEN 63     /* longer words get no suggestion */
#define MAX_LONGOPTS 64

static const struct gw_command *current;

void gw_cli_set_command(const struct gw_command *cmd)
{
	current = cmd;
}

const char *gw_cli_who(void)
{
	static char who[80];

	if (!current)
		return "gearwatch";
	snprintf(who, sizeof who, "gearwatch %s", current->name);
	return who;
}

void gw_cli_usage_line(FILE *out)
{
	if (current)
		fprintf(out, "usage: gearwatch %s %s; see gearwatch %s --help\n", current->name,
			current->synopsis, current->name);
	else
		fprintf(out, "usage: gearwatch COMMAND [options]; see gearwatch --help\n");
}

int gw_cli_usage_error(const char *fmt, ...)
{
	va_list ap;

	fprintf(stderr, "%s: ", gw_cli_who());
	va_start(ap, fmt);
	vfprintf(stderr, fmt, ap);
	va_end(ap);
	fputc('\n', stderr);
	gw_cli_usage_line(stderr);
	return GW_EXIT_USAGE;
}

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

const char *gw_cli_nearest(const char *s, const char *const *names, size_t n)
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
static void option_error(int c, char **argv, const struct option *longopts)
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
				fprintf(stderr, "%s: --%s needs a value\n", gw_cli_who(), o->name);
				return;
			}
		fprintf(stderr, "%s: -%c needs a value\n", gw_cli_who(), optopt);
		return;
	}
	/* glibc leaves optopt 0 for a long option it does not know or cannot tell apart */
	if (optopt == 0 && is_long) {
		const char *near = gw_cli_nearest(name, names, n);

		for (size_t i = 0; i < n; i++)
			n_prefix += strncmp(names[i], name, strlen(name)) == 0;
		if (n_prefix > 1) {
			fprintf(stderr, "%s: --%s is ambiguous:", gw_cli_who(), name);
			for (size_t i = 0; i < n; i++)
				if (strncmp(names[i], name, strlen(name)) == 0)
					fprintf(stderr, " --%s", names[i]);
			fputc('\n', stderr);
		} else if (near) {
			fprintf(stderr, "%s: unknown option --%s; did you mean --%s?\n", gw_cli_who(),
				name, near);
		} else {
			fprintf(stderr, "%s: unknown option --%s\n", gw_cli_who(), name);
		}
		return;
	}
	if (is_long && strchr(arg, '='))
		for (const struct option *o = longopts; o->name; o++)
			if (o->has_arg == no_argument && o->val == optopt &&
			    strncmp(o->name, name, strlen(name)) == 0) {
				fprintf(stderr, "%s: --%s takes no value\n", gw_cli_who(), o->name);
				return;
			}
	fprintf(stderr, "%s: unknown option -%c\n", gw_cli_who(), optopt);
}

int gw_cli_getopt(int argc, char **argv, const char *shortopts, const struct option *longopts)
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
	option_error(c, argv, longopts);
	gw_cli_usage_line(stderr);
	return '?';
}

const char *gw_cli_default_config(void)
{
	static char path[PATH_MAX];
	static const char installed[] = GW_SYSCONFDIR "/gearwatch/gearwatch.conf";
	char exe[PATH_MAX];
	ssize_t n;

	if (access(installed, R_OK) == 0)
		return installed;
	n = readlink("/proc/self/exe", exe, sizeof exe - 1);
	if (n > 0) {
		exe[n] = '\0';
		char *slash = strrchr(exe, '/');

		/* build/gearwatch, or build/VARIANT/gearwatch for the clang and sanitizer builds */
		for (int up = 1; slash && up <= 3; up++) {
			*slash = '\0';
			if (snprintf(path, sizeof path, "%s/etc/gearwatch.conf", exe) < (int)sizeof path &&
			    access(path, R_OK) == 0)
				return path;
			slash = strrchr(exe, '/');
		}
	}
	return "etc/gearwatch.conf";
}

int gw_cli_check_input(const char *path)
{
	struct stat st;
	const char *why;
	/* O_NONBLOCK: a FIFO must not hang the question */
	int fd = open(path, O_RDONLY | O_NONBLOCK | O_CLOEXEC), e = errno;

	if (fd >= 0) {
		const bool dir = fstat(fd, &st) == 0 && S_ISDIR(st.st_mode);

		close(fd);
		if (!dir)
			return GW_EXIT_OK;
		e = EISDIR;
	}
	switch (e) {
	case ENOENT:
		why = "no such file";
		break;
	case EACCES:
	case EPERM:
		why = "permission denied";
		break;
	case EISDIR:
		why = "is a directory";
		break;
	case ENOTDIR:
		why = "a part of the path is not a directory";
		break;
	default:
		why = strerror(e);
	}
	fprintf(stderr, "%s: %s: %s\n", gw_cli_who(), path, why);
	return GW_EXIT_FAILURE;
}

int gw_cli_load_config(const char *path, struct gw_config *cfg)
{
	char err[GW_ERR_MAX];

	if (gw_config_load(path ? path : gw_cli_default_config(), cfg, err) < 0) {
		fprintf(stderr, "%s\n", err);
		return GW_EXIT_FAILURE;
	}
	return GW_EXIT_OK;
}

int gw_cli_parse_double(const char *s, double *out)
{
	char *end;

	errno = 0;
	*out = strtod(s, &end);
	if (end == s || *end || errno || !isfinite(*out))
		return -EINVAL;
	return 0;
}

int gw_cli_curve_client(void *sock, const char *server_key, const char *client_key,
			const char *who)
{
	struct gw_zapauth_keys server, client;
	char err[GW_ERR_MAX];
	int r = GW_EXIT_FAILURE;

	if (!server_key && !client_key)
		return GW_EXIT_OK;
	if (!server_key || !client_key)
		return gw_cli_usage_error("%s needs %s too (CURVE: the daemon's public key and this "
					  "client's key pair)", server_key ? "--server-key" :
					  "--client-key", server_key ? "--client-key" :
					  "--server-key");
	if (!zmq_has("curve")) {
		fprintf(stderr, "%s: this libzmq was built without CURVE security\n", who);
		return GW_EXIT_FAILURE;
	}
	if (gw_cli_check_input(server_key) || gw_cli_check_input(client_key))
		return GW_EXIT_FAILURE;
	if (gw_zapauth_load_keys(server_key, false, &server, err) < 0 ||
	    gw_zapauth_load_keys(client_key, true, &client, err) < 0) {
		fprintf(stderr, "%s: %s\n", who, err);
		goto out;
	}
	if (zmq_setsockopt(sock, ZMQ_CURVE_SERVERKEY, server.public_key, GW_KEY_BYTES) < 0 ||
	    zmq_setsockopt(sock, ZMQ_CURVE_PUBLICKEY, client.public_key, GW_KEY_BYTES) < 0 ||
	    zmq_setsockopt(sock, ZMQ_CURVE_SECRETKEY, client.secret_key, GW_KEY_BYTES) < 0) {
		fprintf(stderr, "%s: cannot set the CURVE keys: %s\n", who, zmq_strerror(errno));
		goto out;
	}
	r = GW_EXIT_OK;
out:
	memset(&client, 0, sizeof client);
	return r;
}

void *gw_cli_handshake_monitor(void *ctx, void *sock)
{
	char addr[64];
	void *mon;
	int zero = 0;

	snprintf(addr, sizeof addr, "inproc://gw-handshake-%p", sock);
	if (zmq_socket_monitor(sock, addr, ZMQ_EVENT_HANDSHAKE_FAILED_NO_DETAIL |
				      ZMQ_EVENT_HANDSHAKE_FAILED_PROTOCOL |
				      ZMQ_EVENT_HANDSHAKE_FAILED_AUTH) < 0)
		return NULL;
	mon = zmq_socket(ctx, ZMQ_PAIR);
	if (!mon)
		return NULL;
	zmq_setsockopt(mon, ZMQ_LINGER, &zero, sizeof zero);
	if (zmq_connect(mon, addr) < 0) {
		zmq_close(mon);
		return NULL;
	}
	return mon;
}

int gw_cli_handshake_failed(void *monitor, bool curve, char *msg, size_t size)
{
	/* an event is [uint16 event, uint32 value] (host order), then the endpoint */
	uint8_t ev[6];
	char where[256] = "";
	uint16_t id;
	uint32_t value;
	int n = zmq_recv(monitor, ev, sizeof ev, ZMQ_DONTWAIT), more = 0;
	size_t more_size = sizeof more;

	if (n < 0)
		return 0;
	zmq_getsockopt(monitor, ZMQ_RCVMORE, &more, &more_size);
	if (more) {
		int w = zmq_recv(monitor, where, sizeof where - 1, 0);

		where[w > 0 ? (w < (int)sizeof where ? w : (int)sizeof where - 1) : 0] = '\0';
	}
	if (n != 6)
		return 0;
	memcpy(&id, ev, 2);
	memcpy(&value, ev + 2, 4);
	if (id == ZMQ_EVENT_HANDSHAKE_FAILED_AUTH)
		snprintf(msg, size, "%s refused this client's key (ZAP status %u): the daemon's "
			 "[publish] curve_allowed_clients must list it (add the line of the "
			 "client's .pub file, send the daemon SIGHUP), then connect again", where,
			 (unsigned)value);
	else if (id == ZMQ_EVENT_HANDSHAKE_FAILED_PROTOCOL &&
		 value == ZMQ_PROTOCOL_ERROR_ZMTP_MECHANISM_MISMATCH)
		snprintf(msg, size, "%s: %s", where, curve ?
			 "the daemon publishes in plaintext: connect without --server-key and "
			 "--client-key" : "the daemon publishes encrypted (CURVE): connect with "
			 "--server-key and --client-key");
	else if (id == ZMQ_EVENT_HANDSHAKE_FAILED_PROTOCOL &&
		 value == ZMQ_PROTOCOL_ERROR_ZMTP_CRYPTOGRAPHIC)
		snprintf(msg, size, "%s: the CURVE handshake failed: is --server-key the public "
			 "key of this daemon's curve_secret_key_file?", where);
	else if (id == ZMQ_EVENT_HANDSHAKE_FAILED_PROTOCOL)
		snprintf(msg, size, "%s: the handshake failed (protocol error 0x%x)", where,
			 (unsigned)value);
	else if (curve)
		snprintf(msg, size, "%s closed the connection during the CURVE handshake: is "
			 "--server-key the public key of the daemon's curve_secret_key_file? "
			 "(trying again)", where);
	else
		snprintf(msg, size, "%s: the handshake failed: %s (trying again)", where,
			 strerror((int)value));
	return id == ZMQ_EVENT_HANDSHAKE_FAILED_NO_DETAIL ? 1 : 2;
}
