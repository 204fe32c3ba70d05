/* gearwatch bridge: gearwatchd's messages into MQTT and PostgreSQL, store-and-forward
 * (bridge.h has the threads, docs/fleet.md the whole picture). */
#include <errno.h>
#include <fcntl.h>
#include <getopt.h>
#include <jansson.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/eventfd.h>
#include <sys/signalfd.h>
#include <sys/stat.h>
#include <unistd.h>

#include "bridge.h"
#include "cli.h"
#include "commands.h"

static const char usage_text[] =
	"usage: gearwatch bridge [--config FILE] [--endpoint ENDPOINT]... [--state-directory DIR]\n"
	"                        [--server-key FILE --client-key FILE] [--verbose]\n"
	"       gearwatch bridge --init-db [--config FILE]\n"
	"       gearwatch bridge --status [--config FILE] [--state-directory DIR]\n\n"
	"Carry what gearwatchd publishes into the plant's MQTT broker ([mqtt]) and PostgreSQL\n"
	"historian ([postgres]), through a spool on disk ([bridge] state_directory, at most\n"
	"spool_max_mb) that keeps every message until each destination has acknowledged it: a\n"
	"broker or database that is down, or a restart of the bridge, loses nothing (when the\n"
	"spool is full, status messages go first, then levels, then features, alarms last).\n"
	"Runs until SIGTERM or SIGINT; SIGUSR1 logs a status line; DIR/status.json is rewritten\n"
	"every second.\n\n"
	"  -c, --config FILE      configuration ([mqtt], [postgres], [bridge]; the default\n"
	"                         endpoint is [bridge] endpoints, else [publish] endpoint)\n"
	"  -e, --endpoint ENDPOINT\n"
	"                         a daemon to subscribe to, instead of the configuration's;\n"
	"                         repeat for several daemons (machines)\n"
	"  -d, --state-directory DIR\n"
	"                         the spool, cursors and status (default [bridge]\n"
	"                         state_directory)\n"
	"  -S, --server-key FILE  CURVE: the daemon's public key (default [bridge]\n"
	"                         server_key_file); needs --client-key\n"
	"  -K, --client-key FILE  CURVE: the bridge's key pair (default [bridge] client_key_file)\n"
	"  -I, --init-db          create the historian's tables ([postgres] conninfo), TimescaleDB\n"
	"                         hypertables when that extension is there, and exit\n"
	"  -s, --status           print the running bridge's DIR/status.json and exit (status 3\n"
	"                         when there is none)\n"
	"  -v, --verbose          log every connection attempt\n"
	"  -h, --help             this text\n";

struct bridge_args {
	const char *config, *state_dir, *server_key, *client_key;
	const char *endpoint[GW_BRIDGE_MAX_ENDPOINTS];
	size_t n_endpoints;
	bool init_db, status, verbose;
};

static int parse_args(int argc, char **argv, struct bridge_args *a)
{
	static const struct option opts[] = {
		{ "config", required_argument, NULL, 'c' },
		{ "endpoint", required_argument, NULL, 'e' },
		{ "state-directory", required_argument, NULL, 'd' },
		{ "server-key", required_argument, NULL, 'S' },
		{ "client-key", required_argument, NULL, 'K' },
		{ "init-db", no_argument, NULL, 'I' },
		{ "status", no_argument, NULL, 's' },
		{ "verbose", no_argument, NULL, 'v' },
		{ "help", no_argument, NULL, 'h' },
		{ NULL, 0, NULL, 0 },
	};
	int c;

	while ((c = gw_cli_getopt(argc, argv, "c:e:d:S:K:Isvh", opts)) != -1) {
		switch (c) {
		case 'c':
			a->config = optarg;
			break;
		case 'e':
			if (a->n_endpoints == GW_BRIDGE_MAX_ENDPOINTS)
				return gw_cli_usage_error("--endpoint: at most %d", GW_BRIDGE_MAX_ENDPOINTS);
			a->endpoint[a->n_endpoints++] = optarg;
			break;
		case 'd':
			a->state_dir = optarg;
			break;
		case 'S':
			a->server_key = optarg;
			break;
		case 'K':
			a->client_key = optarg;
			break;
		case 'I':
			a->init_db = true;
			break;
		case 's':
			a->status = true;
			break;
		case 'v':
			a->verbose = true;
			break;
		case 'h':
			fputs(usage_text, stdout);
			return GW_EXIT_OK;
		default:
			return GW_EXIT_USAGE;
		}
	}
	if (optind < argc)
		return gw_cli_usage_error("unexpected argument '%s'", argv[optind]);
	if (a->init_db && a->status)
		return gw_cli_usage_error("--init-db and --status are separate runs");
	return -1;
}

static int print_status(const char *dir)
{
	char path[4200];
	json_error_t jerr;
	json_t *st;

	snprintf(path, sizeof path, "%s/status.json", dir);
	st = json_load_file(path, 0, &jerr);
	if (!st) {
		fprintf(stderr, "%s: %s: %s (is the bridge running with this state directory?)\n",
			GW_BRIDGE_WHO, path, errno == ENOENT ? "no such file" : jerr.text);
		return GW_EXIT_UNAVAILABLE;
	}
	json_dumpf(st, stdout, JSON_INDENT(2));
	putchar('\n');
	json_decref(st);
	return GW_EXIT_OK;
}

static void write_status(struct gw_bridge *b)
{
	char path[4200], tmp[4210];
	json_t *st = gw_bridge_status_json(b);

	snprintf(path, sizeof path, "%s/status.json", b->state_dir);
	snprintf(tmp, sizeof tmp, "%s.tmp", path);
	if (json_dump_file(st, tmp, JSON_COMPACT) == 0)
		rename(tmp, path);
	json_decref(st);
}

/* SIGUSR1: one line a person reads in the journal. */
static void log_status(struct gw_bridge *b)
{
	json_t *st = gw_bridge_status_json(b), *sp = json_object_get(st, "spool");
	char line[1024];
	size_t n = 0;

	for (int s = 0; s < GW_BRIDGE_SINKS; s++) {
		json_t *k = json_object_get(st, s == GW_BRIDGE_MQTT ? "mqtt" : "postgres");
		json_t *d = json_object_get(k, "delivered");
		json_int_t total = 0;

		if (!json_is_true(json_object_get(k, "enabled")))
			continue;
		for (void *it = json_object_iter(d); it; it = json_object_iter_next(d, it))
			total += json_integer_value(json_object_iter_value(it));
		n += (size_t)snprintf(line + n, sizeof line - n,
				      "%s %s, %lld reconnects, backoff %.1f s, %lld spooled, "
				      "%lld delivered; ", s == GW_BRIDGE_MQTT ? "mqtt" : "postgres",
				      json_is_true(json_object_get(k, "connected")) ? "connected" :
										      "disconnected",
				      (long long)json_integer_value(json_object_get(k, "reconnects")),
				      json_real_value(json_object_get(k, "backoff_s")),
				      (long long)json_integer_value(json_object_get(k, "spooled")),
				      (long long)total);
		if (n >= sizeof line)
			break;
	}
	json_t *dr = json_object_get(sp, "dropped");

	gw_bridge_log("status: %sspool %lld bytes in %lld records, dropped levels %lld features "
		      "%lld alarm %lld status %lld", line,
		      (long long)json_integer_value(json_object_get(sp, "bytes")),
		      (long long)json_integer_value(json_object_get(sp, "records")),
		      (long long)json_integer_value(json_object_get(dr, "levels")),
		      (long long)json_integer_value(json_object_get(dr, "features")),
		      (long long)json_integer_value(json_object_get(dr, "alarm")),
		      (long long)json_integer_value(json_object_get(dr, "status")));
	json_decref(st);
}

/* The endpoints: the command line's, else [bridge] endpoints, else [publish] endpoint. */
static size_t endpoints(const struct bridge_args *a, struct gw_config *cfg, const char **out)
{
	size_t n = 0;

	for (size_t i = 0; i < a->n_endpoints; i++)
		out[n++] = a->endpoint[i];
	if (n)
		return n;
	for (char *save = NULL, *t = strtok_r(cfg->bridge.endpoints, " \t,", &save);
	     t && n < GW_BRIDGE_MAX_ENDPOINTS; t = strtok_r(NULL, " \t,", &save))
		out[n++] = t;
	if (!n)
		out[n++] = cfg->publish.endpoint;
	return n;
}

/* Site and client id: the configuration's, else the host name's. */
static void names(struct gw_bridge *b, const struct gw_config *cfg)
{
	char host[64] = "localhost";

	gethostname(host, sizeof host - 1);
	host[strcspn(host, ".")] = '\0';
	snprintf(b->site, sizeof b->site, "%s", cfg->mqtt.site[0] ? cfg->mqtt.site : host);
	if (cfg->mqtt.client_id[0])
		snprintf(b->client_id, sizeof b->client_id, "%s", cfg->mqtt.client_id);
	else
		snprintf(b->client_id, sizeof b->client_id, "gearwatch-bridge-%s", b->site);
	snprintf(b->prefix, sizeof b->prefix, "%s", cfg->mqtt.topic_prefix);
}

/* Threads started; the main loop of signals, flushes and status until a stop. */
static int serve(struct gw_bridge *b, int sfd)
{
	pthread_t th[3];
	bool started[3] = { false };
	void *(*const fn[3])(void *) = { gw_bridge_recv_thread, gw_bridge_mqtt_thread,
					 gw_bridge_pg_thread };
	char err[GW_ERR_MAX];
	int status = GW_EXIT_OK;

	for (int i = 0; i < 3; i++) {
		if (i > 0 && b->reader[i - 1] < 0)
			continue;
		if (pthread_create(&th[i], NULL, fn[i], b) != 0) {
			gw_bridge_log("cannot start a thread: %s", strerror(errno));
			atomic_store(&b->stop, true);
			status = GW_EXIT_FAILURE;
			break;
		}
		started[i] = true;
	}
	while (!atomic_load(&b->stop)) {
		struct pollfd p = { .fd = sfd, .events = POLLIN };
		struct signalfd_siginfo si;

		if (poll(&p, 1, 1000) > 0 && read(sfd, &si, sizeof si) == (ssize_t)sizeof si) {
			if (si.ssi_signo == SIGUSR1) {
				log_status(b);
			} else {
				gw_bridge_log("stopping (%s)", strsignal((int)si.ssi_signo));
				atomic_store(&b->stop, true);
			}
		}
		if (gw_spool_flush(b->spool, err) < 0)
			gw_bridge_log("%s", err);
		write_status(b);
	}
	for (int i = 0; i < GW_BRIDGE_SINKS; i++) {
		const uint64_t one = 1;

		if (b->wake[i] >= 0 && write(b->wake[i], &one, sizeof one) < 0) {
			/* awake anyway */
		}
	}
	for (int i = 0; i < 3; i++)
		if (started[i])
			pthread_join(th[i], NULL);
	if (gw_spool_flush(b->spool, err) < 0) {
		gw_bridge_log("%s", err);
		status = GW_EXIT_FAILURE;
	}
	write_status(b);
	return status;
}

static int run(const struct bridge_args *a, struct gw_config *cfg)
{
	struct gw_bridge *b = calloc(1, sizeof *b);
	const char *eps[GW_BRIDGE_MAX_ENDPOINTS];
	const char *readers[GW_BRIDGE_SINKS];
	const char *sk = a->server_key, *ck = a->client_key;
	char err[GW_ERR_MAX];
	size_t n_readers = 0;
	int status = GW_EXIT_FAILURE, sfd = -1;
	sigset_t mask;

	if (!b)
		return GW_EXIT_FAILURE;
	b->cfg = cfg;
	b->verbose = a->verbose;
	b->started_s = gw_bridge_now_s();
	pthread_mutex_init(&b->lock, NULL);
	for (int i = 0; i < GW_BRIDGE_SINKS; i++)
		b->wake[i] = -1;
	names(b, cfg);
	snprintf(b->state_dir, sizeof b->state_dir, "%s",
		 a->state_dir ? a->state_dir : cfg->bridge.state_directory);
	if (!cfg->mqtt.host[0] && !cfg->postgres.conninfo[0]) {
		fprintf(stderr, "%s: %s: neither [mqtt] host nor [postgres] conninfo is set: "
			"nowhere to deliver\n", GW_BRIDGE_WHO, cfg->path);
		goto out;
	}
	if (gw_bridge_mqtt_check(cfg))
		goto out;
	b->reader[GW_BRIDGE_MQTT] = b->reader[GW_BRIDGE_PG] = -1;
	if (cfg->mqtt.host[0]) {
		b->reader[GW_BRIDGE_MQTT] = (int)n_readers;
		readers[n_readers++] = "mqtt";
		b->sink[GW_BRIDGE_MQTT].enabled = true;
	}
	if (cfg->postgres.conninfo[0]) {
		b->reader[GW_BRIDGE_PG] = (int)n_readers;
		readers[n_readers++] = "postgres";
		b->sink[GW_BRIDGE_PG].enabled = true;
	}
	if (gw_spool_open(b->state_dir, (uint64_t)(cfg->bridge.spool_max_mb * 1048576.0), readers,
			  n_readers, &b->spool, err) < 0) {
		fprintf(stderr, "%s: %s\n", GW_BRIDGE_WHO, err);
		goto out;
	}
	for (int i = 0; i < GW_BRIDGE_SINKS; i++)
		if (b->reader[i] >= 0 && (b->wake[i] = eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK)) < 0) {
			fprintf(stderr, "%s: eventfd: %s\n", GW_BRIDGE_WHO, strerror(errno));
			goto out;
		}
	if (!sk && !ck && cfg->bridge.server_key_file[0]) {
		sk = cfg->bridge.server_key_file;
		ck = cfg->bridge.client_key_file[0] ? cfg->bridge.client_key_file : NULL;
	}
	const size_t n_eps = endpoints(a, cfg, eps);

	status = gw_bridge_recv_open(b, eps, n_eps, sk, ck, &b->recv);
	if (status)
		goto out;
	/* signals through a signalfd of the main thread: blocked before any thread starts */
	sigemptyset(&mask);
	sigaddset(&mask, SIGINT);
	sigaddset(&mask, SIGTERM);
	sigaddset(&mask, SIGUSR1);
	sigaddset(&mask, SIGHUP);
	pthread_sigmask(SIG_BLOCK, &mask, NULL);
	sfd = signalfd(-1, &mask, SFD_CLOEXEC);
	if (sfd < 0) {
		fprintf(stderr, "%s: signalfd: %s\n", GW_BRIDGE_WHO, strerror(errno));
		status = GW_EXIT_FAILURE;
		goto out;
	}
	struct gw_spool_stats st;

	gw_spool_stats(b->spool, &st);
	gw_bridge_log("site %s, client %s: %zu endpoint%s (%s%s), spool %s (%llu records, "
		      "%.0f MB at most)%s%s%s%s", b->site, b->client_id, n_eps, n_eps > 1 ? "s" : "",
		      eps[0], n_eps > 1 ? ", ..." : "", b->state_dir, (unsigned long long)st.records,
		      cfg->bridge.spool_max_mb, cfg->mqtt.host[0] ? ", MQTT " : "", cfg->mqtt.host,
		      cfg->postgres.conninfo[0] ? ", PostgreSQL" : "", st.corrupt_bytes ?
		      ", a damaged spool tail cut" : "");
	status = serve(b, sfd);
out:
	if (sfd >= 0)
		close(sfd);
	gw_bridge_recv_close(b->recv);
	gw_spool_close(b->spool);
	for (int i = 0; i < GW_BRIDGE_SINKS; i++)
		if (b->wake[i] >= 0)
			close(b->wake[i]);
	pthread_mutex_destroy(&b->lock);
	free(b);
	return status;
}

int gw_cmd_bridge(int argc, char **argv)
{
	struct bridge_args a = { 0 };
	struct gw_config *cfg;
	int st = parse_args(argc, argv, &a);

	if (st >= 0)
		return st;
	cfg = malloc(sizeof *cfg);
	if (!cfg || gw_cli_load_config(a.config, cfg) != 0) {
		free(cfg);
		return GW_EXIT_FAILURE;
	}
	setvbuf(stdout, NULL, _IOLBF, 0);
	setvbuf(stderr, NULL, _IOLBF, 0);
	if (a.status)
		st = print_status(a.state_dir ? a.state_dir : cfg->bridge.state_directory);
	else if (a.init_db)
		st = gw_bridge_pg_init_db(cfg);
	else
		st = run(&a, cfg);
	free(cfg);
	return st;
}
