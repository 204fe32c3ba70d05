/* gearwatch subscribe: print what gearwatchd publishes, report lost messages. */
#include <errno.h>
#include <getopt.h>
#include <jansson.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <zmq.h>

#include "cli.h"
#include "commands.h"
#include "diag/diagnosis.h"
#include "net/protocol.h"

static const char usage_text[] =
	"usage: gearwatch subscribe [ENDPOINT] [--config FILE] [--topic PREFIX] [--json]\n"
	"                           [--count N] [--timeout S] [--until-final]\n"
	"                           [--server-key FILE --client-key FILE]\n\n"
	"Subscribe to gearwatchd and print one line per message: readable, or with --json the\n"
	"message's JSON as published (one object per line, its \"topic\" member included).\n"
	"Lost messages (a jump in a topic's sequence number) and publisher restarts (the\n"
	"sequence starting again) are reported on stderr; the connection is re-established by\n"
	"itself when the daemon restarts.\n\n"
	"  ENDPOINT           e.g. ipc:///run/gearwatch/gearwatchd.sock, tcp://127.0.0.1:5790\n"
	"                     (default: [publish] endpoint of the configuration)\n"
	"  -c, --config FILE  configuration for the default endpoint\n"
	"  -t, --topic PREFIX only topics starting with PREFIX (alarm, features., levels.,\n"
	"                     status.rig1; default: all)\n"
	"  -j, --json         print the JSON of each message\n"
	"  -n, --count N      exit after N messages\n"
	"  -T, --timeout S    exit after S seconds (status 3 if nothing was received)\n"
	"  -f, --until-final  exit after the daemon's final status message (end of a replay)\n"
	"  -S, --server-key FILE\n"
	"                     encrypted (CURVE): the daemon's public key, its .pub file from\n"
	"                     gearwatch keygen; needs --client-key\n"
	"  -K, --client-key FILE\n"
	"                     this client's key pair (.key file, mode 0600), whose public key\n"
	"                     the daemon's curve_allowed_clients lists; a key it does not list\n"
	"                     is refused (exit status 1, the daemon logs the refusal)\n"
	"  -h, --help         this text\n";

#define MAX_TOPICS 64

struct seen {
	char topic[96];
	json_int_t next;
};

static volatile sig_atomic_t interrupted;

static void on_sigint(int sig)
{
	(void)sig;
	interrupted = 1;
}

static double now_s(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

static void check_seq(struct seen *seen, size_t *n_seen, const char *topic, json_int_t seq,
		      unsigned long long *lost)
{
	struct seen *s = NULL;

	for (size_t i = 0; i < *n_seen; i++)
		if (strcmp(seen[i].topic, topic) == 0)
			s = &seen[i];
	if (!s) {
		if (*n_seen == MAX_TOPICS)
			return;
		s = &seen[(*n_seen)++];
		snprintf(s->topic, sizeof s->topic, "%s", topic);
		s->next = seq + 1;
		return;
	}
	if (seq > s->next) {
		fprintf(stderr, "gearwatch subscribe: %s: %lld messages lost (seq %lld to %lld)\n",
			topic, (long long)(seq - s->next), (long long)s->next, (long long)seq - 1);
		*lost += (unsigned long long)(seq - s->next);
	} else if (seq < s->next) {
		fprintf(stderr, "gearwatch subscribe: %s: publisher restarted (seq %lld after %lld)\n",
			topic, (long long)seq, (long long)s->next - 1);
	}
	s->next = seq + 1;
}

/* A string member, or "?" when a message lacks it (printf's %s must not get NULL). */
static const char *getstr(json_t *o, const char *key)
{
	const char *s = json_string_value(json_object_get(o, key));

	return s ? s : "?";
}

static double getnum(json_t *o, const char *key)
{
	json_t *v = json_object_get(o, key);

	return json_is_number(v) ? json_number_value(v) : NAN;
}

/* One readable line per message: the header, then what matters for each topic. */
/* The speed's source only when it is not the tacho: the unusual case is the one to see */
static void print_speed_source(const json_t *m)
{
	const char *src = json_string_value(json_object_get(m, "speed_source"));

	if (src && strcmp(src, "tacho") != 0)
		printf(" speed=%s", src);
}

static void print_readable(const char *topic, json_t *m)
{
	json_t *seq = json_object_get(m, "seq");
	enum gw_topic kind;

	printf("%s #%lld t=%.2fs", topic, (long long)json_integer_value(seq),
	       getnum(m, "stream_time_s"));
	if (gw_topic_parse(topic, strlen(topic), &kind, NULL, NULL) < 0) {
		/* not one of ours: the header alone */
	} else if (kind == GW_TOPIC_FEATURES) {
		json_t *f = json_object_get(m, "features");

		printf(" rpm=%.1f alarm=%s latency=%.1fms",
		       getnum(json_object_get(m, "rpm"), "mean"),
		       json_string_value(json_object_get(m, "alarm_state")), getnum(m, "latency_ms"));
		for (void *it = json_object_iter(f); it; it = json_object_iter_next(f, it)) {
			const char *name = json_object_iter_key(it), *dot = strrchr(name, '.');
			json_t *v = json_object_iter_value(it);


			if (dot && (!strcmp(dot, ".rms") || !strcmp(dot, ".crest") || !strcmp(dot, ".kurtosis") ||
				    !strcmp(dot, ".fm4") || !strcmp(dot, ".env_planet")))
				printf(" %s=%.4g", name, json_number_value(v));
		}
	} else if (kind == GW_TOPIC_LEVELS) {
		json_t *lv = json_object_get(m, "levels");
		const char *st = json_string_value(json_object_get(m, "operating_state"));

		/* every second: the speed, the state and the levels that matter at a glance */
		printf(" rpm=%.1f %s alarm=%s", getnum(m, "rpm"), st ? st : "?",
		       json_string_value(json_object_get(m, "alarm_state")));
		print_speed_source(m);
		for (void *it = json_object_iter(lv); it; it = json_object_iter_next(lv, it)) {
			const char *name = json_object_iter_key(it), *dot = strrchr(name, '.');
			json_t *v = json_object_iter_value(it);

			if (dot && (!strcmp(dot, ".rms") || !strcmp(dot, ".peak") ||
				    !strcmp(dot, ".kurtosis") || !strcmp(dot, ".velocity_rms")))
				printf(" %s=%.4g", name, json_is_number(v) ? json_number_value(v) : NAN);
		}
	} else if (kind == GW_TOPIC_ALARM) {
		json_t *rules = json_object_get(m, "rules");

		printf(" %s%s", getstr(m, "state"),
		       json_is_true(json_object_get(m, "change")) ? " (changed)" : "");
		for (size_t i = 0; i < json_array_size(rules); i++) {
			json_t *r = json_array_get(rules, i);

			printf(" [%s: %s=%.4g %s]", getstr(r, "alarm"), getstr(r, "feature"),
			       getnum(r, "value"), getstr(r, "level"));
		}
		/* the diagnosis' faults: what a rig engineer acts on */
		json_t *faults = json_object_get(m, "faults");

		for (size_t i = 0; i < json_array_size(faults); i++) {
			json_t *f = json_array_get(faults, i);
			json_t *planet = json_object_get(f, "planet");
			struct gw_diag_fault df;
			char text[128] = "?";

			/* as gearwatch diagnose and top print it */
			if (gw_diag_fault_from_json(f, &df) == 0)
				gw_diag_fault_text(&df, text, sizeof text);
			printf(" {%s", text);
			if (json_is_integer(planet))
				printf(" planet %lld", (long long)json_integer_value(planet));
			putchar('}');
		}
	} else if (kind == GW_TOPIC_STATUS) {
		json_t *src = json_object_get(m, "source");

		const char *op = json_string_value(json_object_get(m, "operating_state"));

		printf(" %s%s rpm=%.1f %s alarm=%s frames=%.0f gaps=%.0f lost=%.0f",
		       json_string_value(json_object_get(m, "state")),
		       json_is_true(json_object_get(m, "final")) ? " (final)" : "", getnum(m, "rpm"),
		       op ? op : "?",
		       json_string_value(json_object_get(m, "alarm_state")), getnum(src, "frames"),
		       getnum(src, "gaps"), getnum(src, "lost_frames"));
		print_speed_source(m);
	}
	putchar('\n');
}

struct subscribe_args {
	const char *config, *topic, *endpoint, *server_key, *client_key;
	bool json, until_final;
	double timeout_s;
	long count;
};

/* An exit status, or -1 to go on. */
static int parse_args(int argc, char **argv, struct subscribe_args *a)
{
	static const struct option opts[] = {
		{ "config", required_argument, NULL, 'c' },
		{ "topic", required_argument, NULL, 't' },
		{ "json", no_argument, NULL, 'j' },
		{ "count", required_argument, NULL, 'n' },
		{ "timeout", required_argument, NULL, 'T' },
		{ "until-final", no_argument, NULL, 'f' },
		{ "server-key", required_argument, NULL, 'S' },
		{ "client-key", required_argument, NULL, 'K' },
		{ "help", no_argument, NULL, 'h' },
		{ NULL, 0, NULL, 0 },
	};
	int c;

	while ((c = gw_cli_getopt(argc, argv, "c:t:jn:T:fS:K:h", opts)) != -1) {
		char *end;

		switch (c) {
		case 'c':
			a->config = optarg;
			break;
		case 't':
			a->topic = optarg;
			break;
		case 'j':
			a->json = true;
			break;
		case 'n':
			a->count = strtol(optarg, &end, 10);
			if (*end || a->count < 1)
				return gw_cli_usage_error("--count: expected a positive integer, "
							  "got '%s'", optarg);
			break;
		case 'T':
			if (gw_cli_parse_double(optarg, &a->timeout_s) < 0 || a->timeout_s <= 0)
				return gw_cli_usage_error("--timeout: expected seconds > 0, "
							  "got '%s'", optarg);
			break;
		case 'f':
			a->until_final = true;
			break;
		case 'S':
			a->server_key = optarg;
			break;
		case 'K':
			a->client_key = optarg;
			break;
		case 'h':
			fputs(usage_text, stdout);
			return GW_EXIT_OK;
		default:
			return GW_EXIT_USAGE;
		}
	}
	if (optind < argc)
		a->endpoint = argv[optind++];
	if (optind < argc)
		return gw_cli_usage_error("unexpected argument '%s'", argv[optind]);
	return -1;
}

struct subscriber {
	void *ctx, *sub, *mon;
	bool warned;                 /* of a handshake that libzmq retries */
	struct seen seen[MAX_TOPICS];
	size_t n_seen;
	unsigned long long received, lost;
};

/* The SUB socket on endpoint, and its handshake monitor. 0 or an exit status with the
 * message printed. */
static int open_socket(struct subscriber *s, const struct subscribe_args *a, const char *endpoint)
{
	int ivl = 100, ivl_max = 2000, hb = 1000, hb_timeout = 3000, zero = 0, status;

	s->ctx = zmq_ctx_new();
	s->sub = zmq_socket(s->ctx, ZMQ_SUB);
	zmq_setsockopt(s->sub, ZMQ_RECONNECT_IVL, &ivl, sizeof ivl);
	zmq_setsockopt(s->sub, ZMQ_RECONNECT_IVL_MAX, &ivl_max, sizeof ivl_max);
	zmq_setsockopt(s->sub, ZMQ_HEARTBEAT_IVL, &hb, sizeof hb);
	zmq_setsockopt(s->sub, ZMQ_HEARTBEAT_TIMEOUT, &hb_timeout, sizeof hb_timeout);
	zmq_setsockopt(s->sub, ZMQ_LINGER, &zero, sizeof zero);
	zmq_setsockopt(s->sub, ZMQ_SUBSCRIBE, a->topic, strlen(a->topic));
	status = gw_cli_curve_client(s->sub, a->server_key, a->client_key, "gearwatch subscribe");
	if (status)
		return status;
	s->mon = gw_cli_handshake_monitor(s->ctx, s->sub);
	if (zmq_connect(s->sub, endpoint) < 0) {
		fprintf(stderr, "gearwatch subscribe: cannot connect to '%s': %s\n", endpoint,
			zmq_strerror(errno));
		return GW_EXIT_USAGE;
	}
	return GW_EXIT_OK;
}

/* One message off the socket, printed; *final when it is the daemon's last status. */
static void take_message(struct subscriber *s, const struct subscribe_args *a, bool *final)
{
	char topic_buf[96];
	zmq_msg_t body;
	json_error_t jerr;
	json_t *m;
	int more = 0, n = zmq_recv(s->sub, topic_buf, sizeof topic_buf - 1, 0);
	size_t more_size = sizeof more;

	*final = false;
	if (n < 0)
		return;
	topic_buf[n < (int)sizeof topic_buf - 1 ? n : (int)sizeof topic_buf - 1] = '\0';
	zmq_getsockopt(s->sub, ZMQ_RCVMORE, &more, &more_size);
	if (!more) {
		fprintf(stderr, "gearwatch subscribe: %s: message without a JSON part\n",
			topic_buf);
		return;
	}
	zmq_msg_init(&body);
	if (zmq_msg_recv(&body, s->sub, 0) < 0) {
		zmq_msg_close(&body);
		return;
	}
	m = json_loadb(zmq_msg_data(&body), zmq_msg_size(&body), 0, &jerr);
	if (json_is_object(m)) {
		s->received++;
		check_seq(s->seen, &s->n_seen, topic_buf,
			  json_integer_value(json_object_get(m, "seq")), &s->lost);
		if (a->json)
			printf("%.*s\n", (int)zmq_msg_size(&body), (const char *)zmq_msg_data(&body));
		else
			print_readable(topic_buf, m);
	} else {
		fprintf(stderr, "gearwatch subscribe: %s: invalid JSON at offset %d: %s\n",
			topic_buf, jerr.position, jerr.text);
	}
	*final = m && json_is_true(json_object_get(m, "final"));
	json_decref(m);
	zmq_msg_close(&body);
	/* drain any further parts */
	while (zmq_getsockopt(s->sub, ZMQ_RCVMORE, &more, &more_size) == 0 && more) {
		zmq_msg_t extra;

		zmq_msg_init(&extra);
		zmq_msg_recv(&extra, s->sub, 0);
		zmq_msg_close(&extra);
	}
}

static int run(const struct subscribe_args *a)
{
	struct gw_config *cfg = NULL;
	struct subscriber s = { 0 };
	const char *endpoint = a->endpoint;
	int status;

	if (!endpoint) {
		cfg = malloc(sizeof *cfg);
		if (!cfg || gw_cli_load_config(a->config, cfg) != 0) {
			free(cfg);
			return GW_EXIT_FAILURE;
		}
		endpoint = cfg->publish.endpoint;
	}
	status = open_socket(&s, a, endpoint);
	if (status)
		goto out;
	signal(SIGINT, on_sigint);
	signal(SIGTERM, on_sigint);
	setvbuf(stdout, NULL, _IOLBF, 0);

	const double t_end = a->timeout_s > 0 ? now_s() + a->timeout_s : INFINITY;

	for (;;) {
		zmq_pollitem_t items[2] = { { s.sub, 0, ZMQ_POLLIN, 0 }, { s.mon, 0, ZMQ_POLLIN, 0 } };
		char why[512];
		bool final;

		if (interrupted) {
			status = GW_EXIT_OK;
			break;
		}
		if (now_s() >= t_end) {
			status = s.received ? GW_EXIT_OK : GW_EXIT_UNAVAILABLE;
			if (!s.received)
				fprintf(stderr, "gearwatch subscribe: no message from %s within %g s\n",
					endpoint, a->timeout_s);
			break;
		}
		if (zmq_poll(items, s.mon ? 2 : 1, 200) <= 0)
			continue;
		if (s.mon && items[1].revents) {
			const int failed = gw_cli_handshake_failed(s.mon, a->server_key != NULL, why,
								   sizeof why);

			/* the retried kind once, not at every reconnection */
			if (failed == 2 || (failed == 1 && !s.warned))
				fprintf(stderr, "gearwatch subscribe: %s\n", why);
			s.warned = s.warned || failed == 1;
			if (failed == 2) {
				status = GW_EXIT_FAILURE;
				break;
			}
		}
		if (!items[0].revents)
			continue;
		take_message(&s, a, &final);
		if ((a->count && s.received >= (unsigned long long)a->count) ||
		    (a->until_final && final)) {
			status = GW_EXIT_OK;
			break;
		}
	}
	if (s.lost)
		fprintf(stderr, "gearwatch subscribe: %llu messages received, %llu lost\n", s.received,
			s.lost);
out:
	if (s.mon)
		zmq_close(s.mon);
	zmq_close(s.sub);
	zmq_ctx_term(s.ctx);
	free(cfg);
	return status;
}

int gw_cmd_subscribe(int argc, char **argv)
{
	struct subscribe_args a = { .topic = "" };
	const int st = parse_args(argc, argv, &a);

	return st >= 0 ? st : run(&a);
}
