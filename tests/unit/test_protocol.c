/* The protocol header (common/net/protocol.h) and the control socket that speaks it
 * (daemon/control.h): topics, levels, commands, and what the server refuses before any
 * handler runs. */
#include <errno.h>
#include <jansson.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>
#include <cmocka.h>

#include "base/clock.h"
#include "control.h"
#include "gw_test_tmp.h"
#include "net/protocol.h"

static void test_topics(void **state)
{
	enum gw_topic t = GW_TOPIC_COUNT;
	const char *machine = NULL;
	size_t len = 0;

	(void)state;
	assert_string_equal(gw_topic_kind(GW_TOPIC_ALARM), "alarm");
	assert_string_equal(gw_topic_kind(GW_TOPIC_FEATURES), "features");
	assert_string_equal(gw_topic_kind(GW_TOPIC_STATUS), "status");
	assert_string_equal(gw_topic_kind(GW_TOPIC_LEVELS), "levels");
	assert_string_equal(gw_topic_kind(GW_TOPIC_COUNT), "?");

	assert_int_equal(gw_topic_parse("features.rig1", 13, &t, &machine, &len), 0);
	assert_int_equal(t, GW_TOPIC_FEATURES);
	assert_int_equal(len, 4);
	assert_memory_equal(machine, "rig1", 4);
	/* a ZeroMQ frame is not NUL-terminated: only len bytes count */
	assert_int_equal(gw_topic_parse("alarm.r2XXXX", 8, &t, &machine, &len), 0);
	assert_int_equal(t, GW_TOPIC_ALARM);
	assert_int_equal(len, 2);
	assert_int_equal(gw_topic_parse("status.x", 8, &t, NULL, NULL), 0);
	assert_int_equal(t, GW_TOPIC_STATUS);
	assert_int_equal(gw_topic_parse("levels.rig1", 11, &t, &machine, &len), 0);
	assert_int_equal(t, GW_TOPIC_LEVELS);
	assert_int_equal(len, 4);

	t = GW_TOPIC_COUNT;
	assert_int_equal(gw_topic_parse("alarm.", 6, &t, NULL, NULL), -EINVAL);    /* no machine */
	assert_int_equal(gw_topic_parse("alarm", 5, &t, NULL, NULL), -EINVAL);     /* no dot */
	assert_int_equal(gw_topic_parse("alarms.rig", 10, &t, NULL, NULL), -EINVAL); /* no kind */
	assert_int_equal(gw_topic_parse("alar.rig", 8, &t, NULL, NULL), -EINVAL);
	assert_int_equal(gw_topic_parse(".rig", 4, &t, NULL, NULL), -EINVAL);
	assert_int_equal(gw_topic_parse("features.rig1", 8, &t, NULL, NULL), -EINVAL); /* cut */
	assert_int_equal(gw_topic_parse("level.rig1", 10, &t, NULL, NULL), -EINVAL);
	assert_int_equal(t, GW_TOPIC_COUNT);
}

static void test_levels(void **state)
{
	enum gw_level l = GW_LEVEL_COUNT;

	(void)state;
	/* alarms compare levels as numbers: higher is worse */
	assert_true(GW_LEVEL_OK < GW_LEVEL_ALERT && GW_LEVEL_ALERT < GW_LEVEL_DANGER);
	for (int i = 0; i < GW_LEVEL_COUNT; i++) {
		assert_int_equal(gw_level_parse(gw_level_name((enum gw_level)i), &l), 0);
		assert_int_equal(l, i);
	}
	assert_string_equal(gw_level_name(GW_LEVEL_OK), "ok");
	assert_string_equal(gw_level_name(GW_LEVEL_ALERT), "alert");
	assert_string_equal(gw_level_name(GW_LEVEL_DANGER), "danger");
	assert_string_equal(gw_level_name(GW_LEVEL_COUNT), "?");
	l = GW_LEVEL_DANGER;
	assert_int_equal(gw_level_parse(NULL, &l), -EINVAL);
	assert_int_equal(gw_level_parse("", &l), -EINVAL);
	assert_int_equal(gw_level_parse("Danger", &l), -EINVAL);
	assert_int_equal(gw_level_parse("dangerous", &l), -EINVAL);
	assert_int_equal(l, GW_LEVEL_DANGER); /* untouched on a refusal */
}

static void test_commands(void **state)
{
	enum gw_ctl_cmd c;
	char path[128];

	(void)state;
	for (int i = 0; i < GW_CTL_COUNT; i++) {
		assert_int_equal(gw_ctl_cmd_parse(gw_ctl_cmd_name((enum gw_ctl_cmd)i), &c), 0);
		assert_int_equal(c, i);
		/* what a refusal tells the user names every command */
		assert_non_null(strstr(gw_ctl_usage(), gw_ctl_cmd_name((enum gw_ctl_cmd)i)));
	}
	assert_int_equal(gw_ctl_cmd_parse("learn_baseline", &c), -EINVAL);
	assert_int_equal(gw_ctl_cmd_parse("", &c), -EINVAL);
	assert_true(gw_ctl_cmd_takes_arg(GW_CTL_LEARN_BASELINE));
	assert_false(gw_ctl_cmd_takes_arg(GW_CTL_ACK));
	assert_false(gw_ctl_cmd_takes_arg(GW_CTL_STATUS));

	assert_int_equal(gw_control_path_for("/var/lib/gearwatch", path, sizeof path), 0);
	assert_string_equal(path, "/var/lib/gearwatch/control.sock");
	assert_int_equal(gw_control_path_for("/var/lib/gearwatch", path, 20), -ENAMETOOLONG);
	char dir[200];

	/* fits the buffer, not a sockaddr_un (108 bytes) */
	memset(dir, 'd', sizeof dir - 1);
	dir[0] = '/';
	dir[sizeof dir - 1] = 0;
	char big[300];

	assert_int_equal(gw_control_path_for(dir, big, sizeof big), -ENAMETOOLONG);
}

/* What a subscriber may ask for: our topics' prefixes, nothing else. */
static void test_topic_prefixes(void **state)
{
	static const char *const ok[] = {
		"", "a", "al", "alarm", "alarm.", "alarm.r", "alarm.rig1", "f", "features.",
		"features.rig_1-b", "status", "s", "status.X",
		"features.0123456789012345678901234567890", /* 31 characters of machine */
		"l", "level", "levels", "levels.", "levels.rig1",
		"levels.0123456789012345678901234567890",
	};
	static const char *const refused[] = {
		"alarms", "alarm.rig 1", "alarm.rig/1", "x", "Alarm", "feature.x", "status..",
		"features.01234567890123456789012345678901", /* 32 */
		".alarm", "alarm.\xff", "levels..", "level.rig1", "levelsx",
		"levels.01234567890123456789012345678901",
	};

	(void)state;
	for (size_t i = 0; i < sizeof ok / sizeof ok[0]; i++)
		if (!gw_topic_prefix_ok(ok[i], strlen(ok[i])))
			fail_msg("refused '%s'", ok[i]);
	for (size_t i = 0; i < sizeof refused / sizeof refused[0]; i++)
		if (gw_topic_prefix_ok(refused[i], strlen(refused[i])))
			fail_msg("accepted '%s'", refused[i]);
	/* bytes, not strings: a NUL inside is a stranger's */
	assert_false(gw_topic_prefix_ok("alarm.r\0g", 9));
	assert_true(gw_topic_prefix_ok("alarm.rig1XXXX", 10)); /* only len counts */
	assert_int_equal(GW_TOPIC_PREFIX_MAX, 40);
	/* every kind's longest subscription fits GW_TOPIC_PREFIX_MAX, the longest one exactly */
	size_t longest = 0;

	for (int k = 0; k < GW_TOPIC_COUNT; k++) {
		const size_t n = strlen(gw_topic_kind((enum gw_topic)k)) + 1 + GW_MACHINE_NAME_MAX;

		assert_true(n <= GW_TOPIC_PREFIX_MAX);
		if (n > longest)
			longest = n;
	}
	assert_int_equal(longest, GW_TOPIC_PREFIX_MAX);
	assert_true(gw_machine_name_ok("rig1", 4));
	assert_false(gw_machine_name_ok("", 0));
}

/* The request line as the control server parses it. */
static void test_request_lines(void **state)
{
	char arg[GW_CONTROL_LINE_MAX + 1], why[GW_CONTROL_LINE_MAX + 64];
	char big[GW_CONTROL_LINE_MAX + 2];
	enum gw_ctl_cmd cmd;

	(void)state;
	assert_int_equal(gw_ctl_parse_line("status", 6, &cmd, arg, why), 0);
	assert_int_equal(cmd, GW_CTL_STATUS);
	assert_string_equal(arg, "");
	assert_int_equal(gw_ctl_parse_line(" learn-baseline\t30\r", 19, &cmd, arg, why), 0);
	assert_int_equal(cmd, GW_CTL_LEARN_BASELINE);
	assert_string_equal(arg, "30");
	assert_int_equal(gw_ctl_parse_line("ack\0x", 5, &cmd, arg, why), -EINVAL);
	assert_string_equal(why, "a NUL byte in the request (expected ack, status or "
				 "learn-baseline [SECONDS])");
	memset(big, 'a', sizeof big);
	assert_int_equal(gw_ctl_parse_line(big, GW_CONTROL_LINE_MAX + 1, &cmd, arg, why), -EINVAL);
	assert_non_null(strstr(why, "request longer than 256 bytes"));
	/* the limit itself is a request */
	memcpy(big, "learn-baseline ", 15);
	assert_int_equal(gw_ctl_parse_line(big, GW_CONTROL_LINE_MAX, &cmd, arg, why), 0);
	assert_int_equal(strlen(arg), GW_CONTROL_LINE_MAX - 15);
	assert_int_equal(gw_ctl_parse_line("", 0, &cmd, arg, why), -EINVAL);
	assert_non_null(strstr(why, "empty command"));
	/* bytes that are no UTF-8 are quoted back as '?', or the JSON reply could not be made */
	assert_int_equal(gw_ctl_parse_line("\xff\xfe\x01x", 4, &cmd, arg, why), -EINVAL);
	assert_non_null(strstr(why, "unknown command '???x'"));
}

/* --- the control server ----------------------------------------------------------------- */

struct seen {
	int calls;
	enum gw_ctl_cmd cmd;
	char arg[64];
};

static json_t *handler(enum gw_ctl_cmd cmd, const char *arg, void *user)
{
	struct seen *s = user;

	s->calls++;
	s->cmd = cmd;
	snprintf(s->arg, sizeof s->arg, "%s", arg ? arg : "(none)");
	return json_pack("{s:s}", "handled", gw_ctl_cmd_name(cmd));
}

static int dial(const char *path)
{
	struct sockaddr_un sa = { .sun_family = AF_UNIX };
	const int fd = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);

	assert_true(fd >= 0);
	snprintf(sa.sun_path, sizeof sa.sun_path, "%s", path);
	assert_int_equal(connect(fd, (struct sockaddr *)&sa, sizeof sa), 0);
	return fd;
}

/* Everything the server wrote before it closed (static buffer). */
static const char *read_all(int fd)
{
	static char buf[1024];
	ssize_t n, got = 0;

	while ((n = read(fd, buf + got, sizeof buf - 1 - (size_t)got)) > 0)
		got += n;
	buf[got] = 0;
	return buf;
}

/* Send line to the server at path, let it serve, return its reply (static buffer). */
static const char *ask(struct gw_control *c, const char *path, const char *line)
{
	const int fd = dial(path);
	const char *r;

	assert_int_equal(write(fd, line, strlen(line)), (ssize_t)strlen(line));
	gw_control_on_readable(c);
	r = read_all(fd);
	close(fd);
	return r;
}

static void test_control_server(void **state)
{
	char dir[PATH_MAX], path[200], err[GW_ERR_MAX] = "";
	struct seen seen = { 0 };
	struct gw_control *c = NULL;
	const char *r;

	(void)state;
	assert_int_equal(gw_test_tmpdir(dir, sizeof dir, "protocol"), 0);
	assert_int_equal(gw_control_new(dir, handler, &seen, &c, err), 0);
	assert_int_equal(gw_control_path_for(dir, path, sizeof path), 0);

	r = ask(c, path, "status\n");
	assert_non_null(strstr(r, "\"handled\":\"status\""));
	assert_non_null(strstr(r, "\"ok\":true"));
	assert_int_equal(seen.calls, 1);
	assert_int_equal(seen.cmd, GW_CTL_STATUS);
	assert_string_equal(seen.arg, "(none)");

	r = ask(c, path, "learn-baseline 30\r\n");
	assert_int_equal(seen.calls, 2);
	assert_int_equal(seen.cmd, GW_CTL_LEARN_BASELINE);
	assert_string_equal(seen.arg, "30");
	assert_non_null(strstr(r, "\"ok\":true"));

	/* refused by the server itself: the handler never sees these */
	r = ask(c, path, "frobnicate\n");
	assert_non_null(strstr(r, "\"ok\":false"));
	assert_non_null(strstr(r, "unknown command 'frobnicate' (expected ack, status or "
				  "learn-baseline [SECONDS])"));
	r = ask(c, path, "ack now\n");
	assert_non_null(strstr(r, "ack: too many arguments (expected "));
	r = ask(c, path, "learn-baseline 30 40\n");
	assert_non_null(strstr(r, "learn-baseline: too many arguments"));
	r = ask(c, path, "   \n");
	assert_non_null(strstr(r, "empty command (expected "));
	assert_int_equal(seen.calls, 2);

	/* bounded: a line without its newline within the limit is refused, not waited for */
	char big[GW_CONTROL_LINE_MAX + 40];

	memset(big, 'x', sizeof big - 1);
	big[sizeof big - 1] = '\0';
	r = ask(c, path, big);
	assert_non_null(strstr(r, "request longer than 256 bytes"));

	/* silent clients: GW_CONTROL_MAX_CLIENTS are read at once, one more is told "busy", and
	 * the silent ones are closed when their time is up; the loop never waits on them */
	int silent[GW_CONTROL_MAX_CLIENTS + 1];
	struct gw_control_stats st;

	for (int i = 0; i <= GW_CONTROL_MAX_CLIENTS; i++)
		silent[i] = dial(path);
	gw_control_on_readable(c);
	assert_non_null(strstr(read_all(silent[GW_CONTROL_MAX_CLIENTS]), "busy: 8 requests"));
	gw_control_tick(c, gw_now_ns() + 1000000000ull);
	for (int i = 0; i < GW_CONTROL_MAX_CLIENTS; i++)
		assert_non_null(strstr(read_all(silent[i]), "no complete request within 200 ms"));
	for (int i = 0; i <= GW_CONTROL_MAX_CLIENTS; i++)
		close(silent[i]);
	/* and the socket still serves */
	r = ask(c, path, "status\n");
	assert_non_null(strstr(r, "\"ok\":true"));
	gw_control_stats(c, &st);
	assert_int_equal(st.served, 3);
	assert_int_equal(st.refused_busy, 1);
	assert_int_equal(st.timed_out, GW_CONTROL_MAX_CLIENTS);
	assert_int_equal(st.oversize, 1);
	assert_int_equal(st.malformed, 5); /* frobnicate, 2 x too many, empty, oversize */

	gw_control_free(c);
	assert_int_equal(access(path, F_OK), -1); /* our socket is unlinked */
	assert_int_equal(rmdir(dir), 0);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_topics),
		cmocka_unit_test(test_levels),
		cmocka_unit_test(test_commands),
		cmocka_unit_test(test_topic_prefixes),
		cmocka_unit_test(test_request_lines),
		cmocka_unit_test(test_control_server),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
