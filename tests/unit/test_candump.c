/* candump -l lines: every frame kind, and malformed lines with their column. */
#include <errno.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "io/candump.h"

static struct gw_candump_rec rec;
static size_t col;
static const char *what;

static void test_classic(void **state)
{
	(void)state;
	assert_int_equal(gw_candump_parse("(1436509052.249713) vcan0 044#2A366C2BBA\n", &rec, &col,
					  &what), 0);
	assert_float_equal(rec.time_s, 1436509052.249713, 1e-6);
	assert_string_equal(rec.ifname, "vcan0");
	assert_int_equal(rec.frame.can_id, 0x044);
	assert_int_equal(rec.frame.len, 5);
	assert_int_equal(rec.frame.data[0], 0x2A);
	assert_int_equal(rec.frame.data[4], 0xBA);
	assert_false(rec.fd);
	assert_int_equal(gw_candump_parse("(1.0) can0 123#\n", &rec, &col, &what), 0);
	assert_int_equal(rec.frame.len, 0);
	assert_int_equal(gw_candump_parse("(1.0) can0 123#1122334455667788_9 T\n", &rec, &col,
					  &what), 0);
	assert_int_equal(rec.frame.len, 8);
}

static void test_extended_rtr_error(void **state)
{
	(void)state;
	assert_int_equal(gw_candump_parse("(2.5) can1 12345678#DEADBEEF", &rec, &col, &what), 0);
	assert_int_equal(rec.frame.can_id, 0x12345678u | CAN_EFF_FLAG);
	assert_int_equal(gw_candump_parse("(2.5) can1 123#R3", &rec, &col, &what), 0);
	assert_int_equal(rec.frame.can_id, 0x123u | CAN_RTR_FLAG);
	assert_int_equal(rec.frame.len, 3);
	assert_int_equal(gw_candump_parse("(2.5) can1 20000040#0000000000000000", &rec, &col,
					  &what), 0);
	assert_int_equal(rec.frame.can_id, CAN_ERR_FLAG | 0x40u);
}

static void test_fd(void **state)
{
	char line[256] = "(3.0) can0 100##1";

	(void)state;
	for (int i = 0; i < 12; i++)
		strcat(line, "A5");
	assert_int_equal(gw_candump_parse(line, &rec, &col, &what), 0);
	assert_true(rec.fd);
	assert_int_equal(rec.frame.flags, 1);
	assert_int_equal(rec.frame.len, 12);
	assert_int_equal(rec.frame.data[11], 0xA5);
}

static void expect_bad(const char *line, size_t column, const char *needle)
{
	int r = gw_candump_parse(line, &rec, &col, &what);

	if (r != -EINVAL)
		fail_msg("accepted '%s' (%d)", line, r);
	if (col != column || !strstr(what, needle))
		fail_msg("'%s': column %zu '%s', expected column %zu '%s'", line, col, what, column,
			 needle);
}

static void test_malformed(void **state)
{
	(void)state;
	assert_int_equal(gw_candump_parse("\n", &rec, &col, &what), -ENOMSG);
	assert_int_equal(gw_candump_parse("# comment", &rec, &col, &what), -ENOMSG);
	expect_bad("1.0 can0 123#00", 0, "'('");
	expect_bad("(1.0 can0 123#00", 4, "')'");
	expect_bad("(1.0) can0 12#00", 11, "3 (standard) or 8");
	expect_bad("(1.0) can0 123#0", 16, "pairs of hex");
	expect_bad("(1.0) can0 123#001122334455667788", 31, "at most 8");
	expect_bad("(1.0) can0 123##1001122334455667788", 35, "CAN FD length");
	expect_bad("(1.0) can0 800#00", 11, "7FF");
	expect_bad("(1.0) can0 123#00 junk", 18, "end of the line");
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_classic), cmocka_unit_test(test_extended_rtr_error),
		cmocka_unit_test(test_fd),      cmocka_unit_test(test_malformed),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
