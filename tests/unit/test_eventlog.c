/* The event log: a torn last line is cut at open, a failed append leaves no line and is
 * counted, the last alarm record is found from the end. */
#include <errno.h>
#include <fcntl.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#include <cmocka.h>

#include "eventlog.h"
#include "gw_test_tmp.h"

static char dir[PATH_MAX], path[PATH_MAX], err[GW_ERR_MAX];

static int setup(void **state)
{
	(void)state;
	if (gw_test_tmpdir(dir, sizeof dir, "eventlog") < 0)
		return -1;
	gw_test_path(dir, "events.jsonl", path, sizeof path);
	return 0;
}

static int teardown(void **state)
{
	(void)state;
	unlink(path);
	return rmdir(dir);
}

static void put(const char *text)
{
	FILE *f = fopen(path, "w");

	assert_non_null(f);
	fputs(text, f);
	fclose(f);
}

static char *slurp(void)
{
	static char buf[4096];
	FILE *f = fopen(path, "r");
	size_t n;

	assert_non_null(f);
	n = fread(buf, 1, sizeof buf - 1, f);
	buf[n] = 0;
	fclose(f);
	return buf;
}

static void test_torn_line_cut(void **state)
{
	struct gw_eventlog *l;
	json_t *ev = json_pack("{s:s}", "event", "start");

	(void)state;
	put("{\"event\":\"start\"}\n{\"event\":\"alarm\",\"sta");   /* 18 + 21 bytes */
	assert_int_equal(gw_eventlog_open(dir, &l, err), 0);
	assert_int_equal(gw_eventlog_repaired(l), 21);
	assert_int_equal(gw_eventlog_append(l, ev), 0);
	assert_string_equal(slurp(), "{\"event\":\"start\"}\n{\"event\":\"start\"}\n");
	gw_eventlog_close(l);
	/* nothing to cut the second time, nor in a file of one torn line (cut to empty) */
	assert_int_equal(gw_eventlog_open(dir, &l, err), 0);
	assert_int_equal(gw_eventlog_repaired(l), 0);
	gw_eventlog_close(l);
	put("{\"ev");
	assert_int_equal(gw_eventlog_open(dir, &l, err), 0);
	assert_int_equal(gw_eventlog_repaired(l), 4);
	assert_string_equal(slurp(), "");
	gw_eventlog_close(l);
	json_decref(ev);
}

static void test_last_alarm(void **state)
{
	struct gw_eventlog *l;
	json_t *a;

	(void)state;
	put("{\"event\":\"alarm\",\"diagnosis_state\":\"alert\",\"acknowledged\":false}\n"
	    "{\"event\":\"alarm\",\"diagnosis_state\":\"danger\",\"acknowledged\":true}\n"
	    "{\"event\":\"stop\",\"note\":\"\\\"event\\\":\\\"alarm\\\"\"}\n");
	assert_int_equal(gw_eventlog_open(dir, &l, err), 0);
	a = gw_eventlog_last_alarm(l);
	assert_non_null(a);
	assert_string_equal(json_string_value(json_object_get(a, "diagnosis_state")), "danger");
	assert_true(json_is_true(json_object_get(a, "acknowledged")));
	json_decref(a);
	gw_eventlog_close(l);
	put("{\"event\":\"start\"}\n");
	assert_int_equal(gw_eventlog_open(dir, &l, err), 0);
	assert_null(gw_eventlog_last_alarm(l));
	gw_eventlog_close(l);
}

/* /dev/full in place of the file: every write fails with ENOSPC */
static void test_full_disk_counted(void **state)
{
	struct gw_eventlog *l;
	json_t *ev = json_pack("{s:s}", "event", "alarm");

	(void)state;
	assert_int_equal(symlink("/dev/full", path), 0);
	assert_int_equal(gw_eventlog_open(dir, &l, err), 0);
	assert_int_equal(gw_eventlog_append(l, ev), -ENOSPC);
	assert_int_equal(gw_eventlog_append(l, ev), -ENOSPC);
	assert_int_equal(gw_eventlog_try_append(l, ev), -ENOSPC);   /* not counted */
	assert_int_equal(gw_eventlog_lost(l), 2);
	assert_int_equal(gw_eventlog_lost_pending(l), 2);
	assert_int_equal(gw_eventlog_last_error(l), ENOSPC);
	gw_eventlog_clear_pending(l);
	assert_int_equal(gw_eventlog_lost_pending(l), 0);
	assert_int_equal(gw_eventlog_lost(l), 2);
	gw_eventlog_close(l);
	json_decref(ev);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test_setup_teardown(test_torn_line_cut, setup, teardown),
		cmocka_unit_test_setup_teardown(test_last_alarm, setup, teardown),
		cmocka_unit_test_setup_teardown(test_full_disk_counted, setup, teardown),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
