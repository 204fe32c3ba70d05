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

#include "base/file.h"
#include "net/zapauth.h"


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

int gw_cli_getopt(int argc, char **argv, const char *shortopts, const struct option *longopts)
{
	const int c = gw_cmdline_getopt(argc, argv, shortopts, longopts, gw_cli_who());

	if (c == '?')
		gw_cli_usage_line(stderr);
	return c;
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
	const int r = gw_file_readable(path);

	if (r == 0)
		return GW_EXIT_OK;
	fprintf(stderr, "%s: %s: %s\n", gw_cli_who(), path, gw_file_error(r));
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

int gw_cli_parse_range(const char *s, double *lo, double *hi)
{
	char buf[64], *colon;

	snprintf(buf, sizeof buf, "%s", s);
	colon = strchr(buf, ':');
	if (!colon)
		return -EINVAL;
	*colon = '\0';
	if (gw_cli_parse_double(buf, lo) < 0 || gw_cli_parse_double(colon + 1, hi) < 0 ||
	    *lo < 0 || *hi <= *lo)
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
		/* a CURVE server drops a plaintext client on its greeting; when it closes before
		 * this side has read the server's, libzmq says EPIPE, not the mismatch */
		snprintf(msg, size, "%s: the handshake failed: %s (trying again; if the daemon "
			 "publishes encrypted (CURVE), connect with --server-key and --client-key)",
			 where, strerror((int)value));
	return id == ZMQ_EVENT_HANDSHAKE_FAILED_NO_DETAIL ? 1 : 2;
}
