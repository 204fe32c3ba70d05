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

	t = GW_TOPIC_COUNT;
	assert_int_equal(gw_topic_parse("alarm.", 6, &t, NULL, NULL), -EINVAL);    /* no machine */
	assert_int_equal(gw_topic_parse("alarm", 5, &t, NULL, NULL), -EINVAL);     /* no dot */
	assert_int_equal(gw_topic_parse("alarms.rig", 10, &t, NULL, NULL), -EINVAL); /* no kind */
	assert_int_equal(gw_topic_parse("alar.rig", 8, &t, NULL, NULL), -EINVAL);
	assert_int_equal(gw_topic_parse(".rig", 4, &t, NULL, NULL), -EINVAL);
	assert_int_equal(gw_topic_parse("features.rig1", 8, &t, NULL, NULL), -EINVAL); /* cut */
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

/* Send line to the server at path, let it serve, return its reply (static buffer). */
static const char *ask(struct gw_control *c, const char *path, const char *line)
{
	static char buf[1024];
	struct sockaddr_un sa = { .sun_family = AF_UNIX };
	const int fd = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
	ssize_t n, got = 0;

	assert_true(fd >= 0);
	snprintf(sa.sun_path, sizeof sa.sun_path, "%s", path);
	assert_int_equal(connect(fd, (struct sockaddr *)&sa, sizeof sa), 0);
	assert_int_equal(write(fd, line, strlen(line)), (ssize_t)strlen(line));
	gw_control_on_readable(c);
	while ((n = read(fd, buf + got, sizeof buf - 1 - (size_t)got)) > 0)
		got += n;
	buf[got] = 0;
	close(fd);
	return buf;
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
		cmocka_unit_test(test_control_server),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
