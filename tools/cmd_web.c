/* gearwatch web: the dashboard server (docs/dashboard.md). Options and configuration here;
 * the server is web_server.c, the API web_api.c, the live stream web_live.c. */
#include <errno.h>
#include <fcntl.h>
#include <getopt.h>
#include <limits.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include "cli.h"
#include "commands.h"
#include "net/protocol.h"
#include "net/webreq.h"
#include "web.h"

#define WHO "gearwatch web"
#define PEM_MAX (1 << 20)
#define TOKEN_MIN 16
#define TOKEN_MAX 4096
#define DYGRAPHS_DIR "/usr/share/javascript/dygraphs"

static const char usage_text[] =
	"usage: gearwatch web [--config FILE] [--listen HOST:PORT] [--db FILE] [--assets DIR]\n"
	"                     [--endpoint ENDPOINT | --no-live] [--token-file FILE]\n"
	"                     [--server-key FILE --client-key FILE] [--ready-file FILE]\n\n"
	"Serve the dashboard: a page with the machines' state, trends, the spectrum with the\n"
	"fault orders, the order map, alarms with acknowledge and the captures, and its JSON API\n"
	"(/api/status, features, trend, alarms, spectrum, ordermap, captures, POST /api/ack),\n"
	"read from the history; live updates from gearwatchd's publish port as Server-Sent\n"
	"Events (/events). Without the daemon the page shows the history. Stops on SIGINT or\n"
	"SIGTERM. [web] of the configuration sets the limits, TLS and the token.\n\n"
	"  -c, --config FILE      configuration ([web], [history], [state], [publish], the\n"
	"                         gearbox for the fault orders)\n"
	"  -l, --listen HOST:PORT where to listen (default [web] listen, 127.0.0.1:8790;\n"
	"                         [::1]:8790 for IPv6)\n"
	"  -d, --db FILE          the history (default [history] path, history.sqlite in the\n"
	"                         state directory)\n"
	"  -a, --assets DIR       the page's files (default [web] assets, else web/ beside the\n"
	"                         binary's source tree, else the installed ones)\n"
	"  -e, --endpoint ENDPOINT\n"
	"                         the daemon's publish port (default [publish] endpoint)\n"
	"  -n, --no-live          no live stream: the history only\n"
	"  -t, --token-file FILE  the acknowledge credential (default [web] token_file; without\n"
	"                         one the page is read-only)\n"
	"  -S, --server-key FILE  encrypted publish port: the daemon's public key (.pub)\n"
	"  -K, --client-key FILE  this server's key pair (.key), listed by the daemon\n"
	"  -r, --ready-file FILE  write the port into FILE once listening (for scripts)\n"
	"  -h, --help             this text\n"
	"Exit status 0 after SIGINT or SIGTERM, 1 when it cannot start, 2 for a bad command line.\n";

struct web_args {
	const char *config, *listen, *db, *assets, *endpoint, *token_file, *server_key,
		*client_key, *ready_file;
	bool no_live;
};

static volatile int stop;

static void on_signal(int sig)
{
	(void)sig;
	stop = 1;
}

static int parse_args(int argc, char **argv, struct web_args *a)
{
	static const struct option opts[] = {
		{ "config", required_argument, NULL, 'c' },
		{ "listen", required_argument, NULL, 'l' },
		{ "db", required_argument, NULL, 'd' },
		{ "assets", required_argument, NULL, 'a' },
		{ "endpoint", required_argument, NULL, 'e' },
		{ "no-live", no_argument, NULL, 'n' },
		{ "token-file", required_argument, NULL, 't' },
		{ "server-key", required_argument, NULL, 'S' },
		{ "client-key", required_argument, NULL, 'K' },
		{ "ready-file", required_argument, NULL, 'r' },
		{ "help", no_argument, NULL, 'h' },
		{ NULL, 0, NULL, 0 },
	};
	int c;

	while ((c = gw_cli_getopt(argc, argv, "c:l:d:a:e:nt:S:K:r:h", opts)) != -1) {
		switch (c) {
		case 'c': a->config = optarg; break;
		case 'l': a->listen = optarg; break;
		case 'd': a->db = optarg; break;
		case 'a': a->assets = optarg; break;
		case 'e': a->endpoint = optarg; break;
		case 'n': a->no_live = true; break;
		case 't': a->token_file = optarg; break;
		case 'S': a->server_key = optarg; break;
		case 'K': a->client_key = optarg; break;
		case 'r': a->ready_file = optarg; break;
		case 'h': fputs(usage_text, stdout); return GW_EXIT_OK;
		default: return GW_EXIT_USAGE;
		}
	}
	if (optind < argc)
		return gw_cli_usage_error("unexpected argument '%s'", argv[optind]);
	if (a->no_live && a->endpoint)
		return gw_cli_usage_error("--no-live and --endpoint exclude each other");
	if (!a->server_key != !a->client_key)
		return gw_cli_usage_error("%s needs %s too (CURVE: the daemon's public key and this "
					  "server's key pair)", a->server_key ? "--server-key" :
					  "--client-key", a->server_key ? "--client-key" :
					  "--server-key");
	return -1;
}

/* The whole of a file of at most max bytes, NUL-terminated (malloc'd); NULL with the reason
 * printed. private: refused when others may read it (a credential). */
static char *read_file(const char *what, const char *path, size_t max, bool private)
{
	struct stat st;
	char *buf = NULL;
	ssize_t n;
	int fd;

	if (gw_cli_check_input(path))
		return NULL;
	fd = open(path, O_RDONLY | O_CLOEXEC);
	if (fd < 0 || fstat(fd, &st) < 0) {
		fprintf(stderr, WHO ": %s %s: %s\n", what, path, strerror(errno));
		goto out;
	}
	if (private && (st.st_mode & 0007)) {
		fprintf(stderr, WHO ": %s %s: others may read it (mode %04o); expected mode 0600 "
			"or 0640\n", what, path, (unsigned)(st.st_mode & 07777));
		goto out;
	}
	if (!S_ISREG(st.st_mode) || (size_t)st.st_size > max) {
		fprintf(stderr, WHO ": %s %s: expected a file of at most %zu bytes\n", what, path,
			max);
		goto out;
	}
	buf = malloc((size_t)st.st_size + 1);
	if (!buf)
		goto out;
	n = read(fd, buf, (size_t)st.st_size);
	if (n != st.st_size) {
		fprintf(stderr, WHO ": %s %s: short read\n", what, path);
		free(buf);
		buf = NULL;
		goto out;
	}
	buf[n] = '\0';
out:
	if (fd >= 0)
		close(fd);
	return buf;
}

/* The token: the file's first line without trailing blanks, at least TOKEN_MIN printable
 * characters. */
static char *read_token(const char *path, size_t *len)
{
	char *t = read_file("token_file", path, TOKEN_MAX, true);
	size_t n;

	if (!t)
		return NULL;
	t[strcspn(t, "\r\n")] = '\0';
	n = strlen(t);
	while (n && (t[n - 1] == ' ' || t[n - 1] == '\t'))
		t[--n] = '\0';
	for (size_t i = 0; i < n; i++)
		if (t[i] < 0x21 || t[i] > 0x7e) {
			n = 0;
			break;
		}
	if (n < TOKEN_MIN) {
		fprintf(stderr, WHO ": token_file %s: expected one line of at least %d printable "
			"characters without blanks (e.g. from: head -c 24 /dev/urandom | base64)\n",
			path, TOKEN_MIN);
		free(t);
		return NULL;
	}
	*len = n;
	return t;
}

/* web/ of the source tree beside the binary (build/gearwatch, build/VARIANT/gearwatch), else
 * the installed DATADIR/web. */
static void default_assets(char *out, size_t size)
{
	char exe[PATH_MAX], probe[PATH_MAX + 32];
	ssize_t n = readlink("/proc/self/exe", exe, sizeof exe - 1);

	if (n > 0) {
		exe[n] = '\0';
		char *slash = strrchr(exe, '/');

		for (int up = 1; slash && up <= 3; up++) {
			*slash = '\0';
			snprintf(probe, sizeof probe, "%s/web/index.html", exe);
			if (access(probe, R_OK) == 0 &&
			    snprintf(out, size, "%s/web", exe) < (int)size)
				return;
			slash = strrchr(exe, '/');
		}
	}
	snprintf(out, size, "%s/web", GW_DATADIR);
}

static int run(const struct web_args *a)
{
	struct gw_config *cfg = malloc(sizeof *cfg);
	struct gw_web_opts o = { 0 };
	char assets[PATH_MAX], db[PATH_MAX], control[sizeof(((struct sockaddr_un *)0)->sun_path)];
	char err[GW_ERR_MAX], *token = NULL, *cert = NULL, *key = NULL;
	const char *token_file, *server_key = a->server_key, *client_key = a->client_key;
	struct sigaction sa = { .sa_handler = on_signal };
	int st = GW_EXIT_FAILURE;

	if (!cfg || gw_cli_load_config(a->config, cfg) != 0)
		goto out;
	const struct gw_web_cfg *w = &cfg->web;

	if (a->assets)
		snprintf(assets, sizeof assets, "%s", a->assets);
	else if (w->assets[0])
		snprintf(assets, sizeof assets, "%s", w->assets);
	else
		default_assets(assets, sizeof assets);
	if (a->db)
		snprintf(db, sizeof db, "%s", a->db);
	else
		gw_config_history_path(cfg, db, sizeof db);
	if (!db[0]) {
		fprintf(stderr, WHO ": no history: [history] is disabled or its path empty (--db "
			"names one)\n");
		goto out;
	}
	if (gw_control_path_for(cfg->state_directory, control, sizeof control) < 0) {
		fprintf(stderr, WHO ": [state] directory %s: socket path too long\n",
			cfg->state_directory);
		goto out;
	}
	token_file = a->token_file ? a->token_file : w->token_file[0] ? w->token_file : NULL;
	if (token_file && !(token = read_token(token_file, &o.token_len)))
		goto out;
	if (w->cert_file[0]) {
		cert = read_file("cert_file", w->cert_file, PEM_MAX, false);
		key = cert ? read_file("key_file", w->key_file, PEM_MAX, true) : NULL;
		if (!key)
			goto out;
	}
	if (!server_key && w->curve_server_key[0]) {
		server_key = w->curve_server_key;
		client_key = w->curve_client_key;
	}
	o.cfg = cfg;
	o.listen = a->listen ? a->listen : w->listen;
	if (a->listen) {
		/* the configuration's rules for [web] listen hold for --listen too */
		struct gw_webreq_err e = { 0 };
		char host[256];
		unsigned port;
		bool v6;

		if (gw_webreq_listen_parse(a->listen, host, sizeof host, &port, &v6, &e) < 0) {
			st = gw_cli_usage_error("--listen: %s", e.msg);
			goto out;
		}
		if (!gw_webreq_host_is_loopback(host) && !cert && !w->allow_plaintext_remote) {
			fprintf(stderr, WHO ": --listen %s is reachable from the network: set [web] "
				"cert_file and key_file (HTTPS), or allow_plaintext_remote = yes\n",
				a->listen);
			goto out;
		}
	}
	o.assets = assets;
	o.js_dir = DYGRAPHS_DIR;
	o.db_path = db;
	o.state_dir = cfg->state_directory;
	o.control_path = control;
	o.endpoint = a->no_live ? NULL : a->endpoint ? a->endpoint : cfg->publish.endpoint;
	o.server_key = server_key;
	o.client_key = client_key;
	o.token = token;
	o.cert_pem = cert;
	o.key_pem = key;
	o.max_clients = w->max_clients;
	o.max_connections = w->max_connections;
	o.max_per_ip = w->max_per_ip;
	o.timeout_s = w->timeout_s;
	o.ready_file = a->ready_file;
	sigaction(SIGINT, &sa, NULL);
	sigaction(SIGTERM, &sa, NULL);
	signal(SIGPIPE, SIG_IGN);
	if (gw_web_run(&o, &stop, err) < 0) {
		fprintf(stderr, WHO ": %s\n", err);
		goto out;
	}
	st = GW_EXIT_OK;
out:
	if (token)
		memset(token, 0, o.token_len);
	if (key)
		memset(key, 0, strlen(key));
	free(token);
	free(cert);
	free(key);
	free(cfg);
	return st;
}

int gw_cmd_web(int argc, char **argv)
{
	struct web_args a = { 0 };
	const int st = parse_args(argc, argv, &a);

	return st >= 0 ? st : run(&a);
}
