/* The CAN frame decoder: sample blocks, sequence gaps, tacho rendering, counters. */
#include <errno.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "io/can_decode.h"

#define BLOCK 64
#define CH 3

static struct gw_can_map base_map(void)
{
	struct gw_can_map m = {
		.can = { .accel_id = 0x100, .tacho_id = 0x101, .accel_channels = 2, .sample_bytes = 2,
			 .byte_order = GW_LITTLE_ENDIAN, .lsb_v = 0.001,
			 .tacho_mode = GW_CAN_TACHO_PULSE, .tacho_high_v = 5.0,
			 .pulse_width_frames = 4 },
		.channels = CH, .tacho_channel = 2, .pulses_per_rev = 1, .threshold_v = 2.5,
		.block_frames = BLOCK,
	};
	return m;
}

/* Classic accel frame: seq, then one sample frame ch0 = v, ch1 = -v (16-bit little endian). */
static struct canfd_frame accel(uint8_t seq, int16_t v)
{
	struct canfd_frame f = { .can_id = 0x100, .len = 8 };
	uint16_t a = (uint16_t)v, b = (uint16_t)-v;

	f.data[0] = seq;
	f.data[1] = (uint8_t)(a & 0xff);
	f.data[2] = (uint8_t)(a >> 8);
	f.data[3] = (uint8_t)(b & 0xff);
	f.data[4] = (uint8_t)(b >> 8);
	return f;
}

static struct canfd_frame tacho(uint8_t seq, uint8_t ref, uint8_t idx, uint16_t value)
{
	struct canfd_frame f = { .can_id = 0x101, .len = 5 };

	f.data[0] = seq;
	f.data[1] = ref;
	f.data[2] = idx;
	f.data[3] = (uint8_t)(value & 0xff);
	f.data[4] = (uint8_t)(value >> 8);
	return f;
}

static struct gw_can_decoder *make(const struct gw_can_map *m)
{
	struct gw_can_decoder *d;
	char err[GW_ERR_MAX];

	assert_int_equal(gw_can_decoder_new(m, &d, err), 0);
	return d;
}

static void test_full_block(void **state)
{
	struct gw_can_map m = base_map();
	struct gw_can_decoder *d = make(&m);
	float out[BLOCK * CH];
	struct gw_can_block_info info;

	(void)state;
	for (int i = 0; i < BLOCK; i++) {
		struct canfd_frame f = accel((uint8_t)i, (int16_t)(i * 10));

		assert_int_equal(gw_can_decoder_push(d, &f, false), i == BLOCK - 1);
	}
	assert_int_equal(gw_can_decoder_take(d, out, false, &info), BLOCK);
	assert_int_equal(info.first_frame, 0);
	assert_false(info.gap_before);
	for (int i = 0; i < BLOCK; i++) {
		assert_float_equal(out[i * CH], i * 10 * 0.001, 1e-6);
		assert_float_equal(out[i * CH + 1], -i * 10 * 0.001, 1e-6);
		assert_float_equal(out[i * CH + 2], 0, 0);
	}
	assert_int_equal(gw_can_decoder_take(d, out, true, &info), 0);
	assert_int_equal(gw_can_decoder_counters(d)->accel_frames, BLOCK);
	gw_can_decoder_free(d);
}

/* Frames 0..9, then 13: three frames lost, a short block, then a gap-flagged one. */
static void test_sequence_gap(void **state)
{
	struct gw_can_map m = base_map();
	struct gw_can_decoder *d = make(&m);
	float out[BLOCK * CH];
	struct gw_can_block_info info;
	struct canfd_frame f;

	(void)state;
	for (int i = 0; i < 10; i++) {
		f = accel((uint8_t)i, 1);
		assert_int_equal(gw_can_decoder_push(d, &f, false), 0);
	}
	f = accel(13, 2);
	assert_int_equal(gw_can_decoder_push(d, &f, false), 1);
	assert_int_equal(gw_can_decoder_take(d, out, false, &info), 10);
	assert_int_equal(info.first_frame, 0);
	assert_false(info.gap_before);
	f = accel(14, 3);
	gw_can_decoder_push(d, &f, false);
	assert_int_equal(gw_can_decoder_take(d, out, true, &info), 2);
	assert_int_equal(info.first_frame, 13);
	assert_true(info.gap_before);
	assert_float_equal(out[0], 0.002, 1e-6);
	assert_float_equal(out[CH], 0.003, 1e-6);
	assert_int_equal(gw_can_decoder_counters(d)->lost_frames, 3);
	assert_int_equal(gw_can_decoder_counters(d)->lost_samples, 3);
	/* the counter wraps 255 -> 0 without a gap */
	for (int i = 15; i < 260; i++) {
		f = accel((uint8_t)i, 0);
		if (gw_can_decoder_push(d, &f, false))
			gw_can_decoder_take(d, out, false, &info);
	}
	assert_int_equal(gw_can_decoder_counters(d)->lost_frames, 3);
	gw_can_decoder_free(d);
}

static void test_counters(void **state)
{
	struct gw_can_map m = base_map();
	struct gw_can_decoder *d = make(&m);
	struct canfd_frame unknown = { .can_id = 0x200, .len = 8 };
	struct canfd_frame err = { .can_id = CAN_ERR_FLAG | CAN_ERR_CRTL, .len = 8 };
	struct canfd_frame busoff = { .can_id = CAN_ERR_FLAG | CAN_ERR_BUSOFF, .len = 8 };
	struct canfd_frame rtr = { .can_id = 0x100 | CAN_RTR_FLAG };
	struct canfd_frame shortf = { .can_id = 0x100, .len = 3 };
	struct canfd_frame ext = { .can_id = 0x100 | CAN_EFF_FLAG, .len = 8 };
	const struct gw_can_counters *c = gw_can_decoder_counters(d);

	(void)state;
	gw_can_decoder_push(d, &unknown, false);
	gw_can_decoder_push(d, &err, false);
	gw_can_decoder_push(d, &busoff, false);
	gw_can_decoder_push(d, &rtr, false);
	gw_can_decoder_push(d, &shortf, false);
	gw_can_decoder_push(d, &ext, false); /* extended 0x100 is accel id 0x100 too */
	assert_int_equal(c->frames, 6);
	assert_int_equal(c->unknown_ids, 1);
	assert_int_equal(c->error_frames, 2);
	assert_int_equal(c->bus_off, 1);
	assert_int_equal(c->remote, 1);
	assert_int_equal(c->malformed, 1);
	assert_int_equal(c->accel_frames, 1);
	gw_can_decoder_free(d);
}

/* Linear interpolation of the rendered tacho must cross threshold_v at the pulse time. */
static double crossing(const float *out, int from)
{
	for (int k = from; k + 1 < BLOCK; k++) {
		double a = out[k * CH + 2], b = out[(k + 1) * CH + 2];

		if (a < 2.5 && b >= 2.5)
			return k + (2.5 - a) / (b - a);
	}
	return -1;
}

static void test_pulse_rendering(void **state)
{
	struct gw_can_map m = base_map();
	struct gw_can_decoder *d = make(&m);
	float out[BLOCK * CH];
	struct gw_can_block_info info;
	struct canfd_frame f;

	(void)state;
	for (int i = 0; i < BLOCK; i++) {
		f = accel((uint8_t)i, 0);
		gw_can_decoder_push(d, &f, false);
		if (i == 30) {
			f = tacho(0, 10, 0, 0x4000); /* 10.25 */
			gw_can_decoder_push(d, &f, false);
			f = tacho(1, 20, 0, 0xC000); /* 20.75 */
			gw_can_decoder_push(d, &f, false);
			f = tacho(2, 200, 0, 0);     /* refers to a frame never seen */
			gw_can_decoder_push(d, &f, false);
		}
	}
	assert_int_equal(gw_can_decoder_take(d, out, false, &info), BLOCK);
	assert_float_equal(crossing(out, 0), 10.25, 1e-5);
	assert_float_equal(crossing(out, 12), 20.75, 1e-5);
	assert_float_equal(out[13 * CH + 2], 5.0, 0);  /* high for pulse_width_frames */
	assert_float_equal(out[15 * CH + 2], 0.0, 0);  /* then low */
	assert_float_equal(out[5 * CH + 2], 0.0, 0);
	assert_int_equal(gw_can_decoder_counters(d)->pulses, 2);
	assert_int_equal(gw_can_decoder_counters(d)->unmatched_pulses, 1);
	gw_can_decoder_free(d);
}

/* Encoder angle: 2 pulses per rev, readings 0.1875 rev at t = 0 and 0.5625 rev at t = 20:
 * the half-turn is crossed at t = (0.5 - 0.1875) / 0.375 * 20 = 16.667. */
static void test_angle_mode(void **state)
{
	struct gw_can_map m = base_map();
	struct gw_can_decoder *d;
	float out[BLOCK * CH];
	struct gw_can_block_info info;
	struct canfd_frame f;

	(void)state;
	m.can.tacho_mode = GW_CAN_TACHO_ANGLE;
	m.pulses_per_rev = 2;
	d = make(&m);
	for (int i = 0; i < BLOCK; i++) {
		f = accel((uint8_t)i, 0);
		gw_can_decoder_push(d, &f, false);
		if (i == 0) {
			f = tacho(0, 0, 0, 0x3000);
			gw_can_decoder_push(d, &f, false);
		}
		if (i == 20) {
			f = tacho(1, 20, 0, 0x9000);
			gw_can_decoder_push(d, &f, false);
		}
	}
	assert_int_equal(gw_can_decoder_take(d, out, false, &info), BLOCK);
	assert_float_equal(crossing(out, 0), 50.0 / 3.0, 1e-4);
	assert_int_equal(gw_can_decoder_counters(d)->pulses, 1);
	gw_can_decoder_free(d);
}

/* CAN FD: 3-byte big-endian samples, 63 / 6 = 10 sample frames per frame. */
static void test_fd_big_endian(void **state)
{
	struct gw_can_map m = base_map();
	struct gw_can_decoder *d;
	float out[BLOCK * CH];
	struct gw_can_block_info info;
	struct canfd_frame f = { .can_id = 0x100, .len = 64 };

	(void)state;
	m.can.sample_bytes = 3;
	m.can.byte_order = GW_BIG_ENDIAN;
	m.can.tacho_id = -1;
	d = make(&m);
	for (int seq = 0; seq < 7; seq++) {
		f.data[0] = (uint8_t)seq;
		for (int i = 0; i < 10; i++) {
			uint8_t *p = f.data + 1 + i * 6;

			/* ch0 = +1000 = 0x0003E8, ch1 = -2 = 0xFFFFFE */
			p[0] = 0x00, p[1] = 0x03, p[2] = 0xE8;
			p[3] = 0xFF, p[4] = 0xFF, p[5] = 0xFE;
		}
		gw_can_decoder_push(d, &f, true);
	}
	assert_int_equal(gw_can_decoder_take(d, out, false, &info), BLOCK);
	assert_float_equal(out[0], 1.0, 1e-6);
	assert_float_equal(out[1], -0.002, 1e-7);
	assert_int_equal(gw_can_decoder_take(d, out, true, &info), 70 - BLOCK);
	assert_int_equal(info.first_frame, BLOCK);
	gw_can_decoder_free(d);
}

static void test_bad_mapping(void **state)
{
	struct gw_can_map m = base_map();
	struct gw_can_decoder *d;
	char err[GW_ERR_MAX];

	(void)state;
	m.can.accel_channels = 16;
	m.can.sample_bytes = 4; /* 64 bytes + sequence byte: too big for CAN FD */
	assert_int_equal(gw_can_decoder_new(&m, &d, err), -EINVAL);
	assert_non_null(strstr(err, "do not fit"));
	m = base_map();
	m.tacho_channel = 1; /* collides with accel channel 1 */
	assert_int_equal(gw_can_decoder_new(&m, &d, err), -EINVAL);
	assert_non_null(strstr(err, "[tacho] channel 1"));
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_full_block),     cmocka_unit_test(test_sequence_gap),
		cmocka_unit_test(test_counters),       cmocka_unit_test(test_pulse_rendering),
		cmocka_unit_test(test_angle_mode),     cmocka_unit_test(test_fd_big_endian),
		cmocka_unit_test(test_bad_mapping),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
