/* PCM to float: full scale, sign, byte order, non-finite floats. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "io/sample_convert.h"

static void test_formats(void **state)
{
	const uint8_t s16[] = { 0x00, 0x80, 0xff, 0x7f, 0x00, 0x40 };       /* -32768 32767 16384 */
	const uint8_t s24[] = { 0x00, 0x00, 0x80, 0xff, 0xff, 0xff, 0x00, 0x00, 0x40 };
	const uint8_t s32[] = { 0x00, 0x00, 0x00, 0x80, 0x00, 0x00, 0x00, 0x40 };
	float f[3], in[3] = { 0.5f, -0.25f, NAN };
	uint8_t raw[12];

	(void)state;
	assert_int_equal(gw_sample_bytes(GW_FMT_S24_3LE), 3);
	gw_sample_to_float(GW_FMT_S16_LE, s16, 3, 10.0f, f);
	assert_float_equal(f[0], -10.0, 1e-6);
	assert_float_equal(f[1], 10.0 * 32767 / 32768, 1e-5);
	assert_float_equal(f[2], 5.0, 1e-6);
	gw_sample_to_float(GW_FMT_S24_3LE, s24, 3, 1.0f, f);
	assert_float_equal(f[0], -1.0, 1e-7);
	assert_float_equal(f[1], -1.0 / 8388608, 1e-12);
	assert_float_equal(f[2], 0.5, 1e-7);
	gw_sample_to_float(GW_FMT_S32_LE, s32, 2, 2.0f, f);
	assert_float_equal(f[0], -2.0, 1e-7);
	assert_float_equal(f[1], 1.0, 1e-7);
	memcpy(raw, in, sizeof raw); /* the test host is little endian, as FLOAT_LE */
	assert_int_equal(gw_sample_to_float(GW_FMT_FLOAT_LE, raw, 3, 4.0f, f), 1);
	assert_float_equal(f[0], 2.0, 0);
	assert_float_equal(f[1], -1.0, 0);
	assert_float_equal(f[2], 0.0, 0);
}

int main(void)
{
	const struct CMUnitTest tests[] = { cmocka_unit_test(test_formats) };

	return cmocka_run_group_tests(tests, NULL, NULL);
}
