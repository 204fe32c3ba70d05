#include "cli.h"

#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <zmq.h>

#include "zapauth.h"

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

int gw_cli_load_config(const char *path, struct gw_config *cfg)
{
	char err[GW_ERR_MAX];

	if (gw_config_load(path ? path : gw_cli_default_config(), cfg, err) < 0) {
		fprintf(stderr, "%s\n", err);
		return 1;
	}
	return 0;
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
	int r = 2;

	if (!server_key && !client_key)
		return 0;
	if (!server_key || !client_key) {
		fprintf(stderr, "%s: %s needs %s too (CURVE: the daemon's public key and this "
			"client's key pair)\n", who, server_key ? "--server-key" : "--client-key",
			server_key ? "--client-key" : "--server-key");
		return 2;
	}
	if (!zmq_has("curve")) {
		fprintf(stderr, "%s: this libzmq was built without CURVE security\n", who);
		return 2;
	}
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
	r = 0;
out:
	memset(&client, 0, sizeof client);
	return r;
}
