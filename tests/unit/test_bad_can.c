/* Bad CAN traffic through the daemon's CAN source on a socketpair (the descriptor the driver
 * documents for tests): lengths beyond the frame type, datagrams of neither CAN_MTU nor
 * CANFD_MTU, frames too short for the mapping, unknown ids, remote requests, error frames and
 * bus-off, accel and tacho sequence gaps including a wrap of the counter. Everything must be
 * counted, the good samples decoded exactly, and the block after a gap flagged, starting
 * after the lost samples. */
#include <errno.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>
#include <cmocka.h>

#include "source.h"

#define LSB (10.0 / 32768)   /* the default [can] lsb_v */

static char err[GW_ERR_MAX];

struct rig {
	struct gw_source *s;
	int peer;
};

static struct rig open_rig(void)
{
	struct rig r;
	int sv[2];

	assert_int_equal(socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0, sv), 0);
	struct gw_config cfg;

	r.s = malloc(sizeof *r.s);
	assert_non_null(r.s);
	gw_config_defaults(&cfg);
	cfg.source.type = GW_SOURCE_CAN;
	cfg.source.channels = 2;
	cfg.source.block_frames = 64;
	gw_source_init(r.s, &cfg);
	assert_ptr_equal(r.s->ops, &gw_source_can_ops);
	assert_int_equal(gw_source_can_open_fd(r.s, sv[0], err), 0);
	r.peer = sv[1];
	return r;
}

static void send_raw(const struct rig *r, const void *buf, size_t n)
{
	assert_int_equal(send(r->peer, buf, n, 0), (ssize_t)n);
}

/* Classic accel frame of seq with one sample frame (ch0, ch1), 2 bytes little endian. */
static void send_accel(const struct rig *r, uint8_t seq, int16_t ch0, int16_t ch1)
{
	struct can_frame f = { .can_id = 0x100, .len = 5 };

	f.data[0] = seq;
	memcpy(f.data + 1, &ch0, 2);
	memcpy(f.data + 3, &ch1, 2);
	send_raw(r, &f, sizeof f);
}

struct result {
	int last;
	uint64_t frames, gaps;
	uint64_t gap_first[4];
	float sample[256 * 2];
};

static void drain(struct rig *r, struct result *res)
{
	float buf[64 * 2];

	close(r->peer);
	memset(res, 0, sizeof *res);
	for (int guard = 0; guard < 10000; guard++) {
		struct gw_block blk = { .capacity = 64, .channels = 2, .data = buf };
		int k = r->s->ops->read(r->s, &blk);

		if (blk.n_frames) {
			if (blk.gap_before && res->gaps < 4)
				res->gap_first[res->gaps] = blk.first_frame;
			res->gaps += blk.gap_before;
			for (uint32_t i = 0; i < blk.n_frames * 2 && blk.first_frame * 2 + i < 512; i++)
				res->sample[blk.first_frame * 2 + i] = buf[i];
			res->frames += blk.n_frames;
		}
		if (k != 1) {
			res->last = k;
			break;
		}
	}
}

static void close_rig(struct rig *r)
{
	r->s->ops->close(r->s);
	free(r->s);
}

static void test_lengths_ids_errors(void **state)
{
	struct rig r = open_rig();
	struct result res;
	struct can_frame f;
	struct canfd_frame fd;
	uint8_t junk[10] = { 0 };

	(void)state;
	send_accel(&r, 0, 1000, -1000);
	/* a classic frame claiming 12 bytes: malformed */
	f = (struct can_frame){ .can_id = 0x100, .len = 12 };
	send_raw(&r, &f, sizeof f);
	/* a datagram of 10 bytes: neither MTU */
	send_raw(&r, junk, 10);
	/* an accel frame with only the sequence byte: no sample frame in it */
	f = (struct can_frame){ .can_id = 0x100, .len = 1, .data = { 1 } };
	send_raw(&r, &f, sizeof f);
	/* unknown standard and extended ids, a remote request */
	f = (struct can_frame){ .can_id = 0x7FF, .len = 8 };
	send_raw(&r, &f, sizeof f);
	f = (struct can_frame){ .can_id = 0x1000100 | CAN_EFF_FLAG, .len = 8 };
	send_raw(&r, &f, sizeof f);
	f = (struct can_frame){ .can_id = 0x100 | CAN_RTR_FLAG, .len = 5 };
	send_raw(&r, &f, sizeof f);
	/* error frames: a controller problem and bus-off */
	f = (struct can_frame){ .can_id = CAN_ERR_FLAG | CAN_ERR_CRTL, .len = 8 };
	send_raw(&r, &f, sizeof f);
	f = (struct can_frame){ .can_id = CAN_ERR_FLAG | CAN_ERR_BUSOFF, .len = 8 };
	send_raw(&r, &f, sizeof f);
	/* a CAN FD frame with a length beyond 64 */
	memset(&fd, 0, sizeof fd);
	fd.can_id = 0x100;
	fd.len = 65;
	send_raw(&r, &fd, sizeof fd);
	/* the stream goes on: seq 1 (the short frame did not count as accel) */
	send_accel(&r, 1, -32768, 32767);
	drain(&r, &res);

	const struct gw_source_stats *st = &r.s->stats;

	assert_int_equal(res.last, -ENODATA);
	assert_int_equal(res.frames, 2);
	assert_int_equal(res.gaps, 0);
	assert_float_equal(res.sample[0], 1000 * LSB, 1e-7);
	assert_float_equal(res.sample[1], -1000 * LSB, 1e-7);
	assert_float_equal(res.sample[2], -32768 * LSB, 1e-7);
	assert_float_equal(res.sample[3], 32767 * LSB, 1e-7);
	assert_int_equal(st->bad_mtu, 1);
	assert_int_equal(st->can.malformed, 3);
	assert_int_equal(st->can.unknown_ids, 2);
	assert_int_equal(st->can.remote, 1);
	assert_int_equal(st->can.error_frames, 2);
	assert_int_equal(st->can.bus_off, 1);
	assert_int_equal(st->can.accel_frames, 2);
	assert_int_equal(st->can.lost_frames, 0);
	close_rig(&r);
}

static void test_sequence_gaps(void **state)
{
	struct rig r = open_rig();
	struct result res;

	(void)state;
	/* seq 250..255, 0..2 (a wrap, no gap), then 6..9 (3, 4, 5 lost), then 9 again (a
	 * repeat: 255 frames "lost" by the counter's arithmetic), then 10 */
	for (int i = 0; i < 9; i++)
		send_accel(&r, (uint8_t)(250 + i), (int16_t)i, (int16_t)-i);
	for (int i = 6; i <= 9; i++)
		send_accel(&r, (uint8_t)i, (int16_t)(100 + i), 0);
	drain(&r, &res);
	assert_int_equal(res.last, -ENODATA);
	assert_int_equal(res.frames, 13);
	assert_int_equal(res.gaps, 1);
	/* 9 frames before the gap, 3 lost: the next block starts at stream frame 12 */
	assert_int_equal(res.gap_first[0], 12);
	assert_int_equal(r.s->stats.can.lost_frames, 3);
	assert_int_equal(r.s->stats.can.lost_samples, 3);
	for (int i = 0; i < 9; i++)
		assert_float_equal(res.sample[2 * i], i * LSB, 1e-7);
	for (int i = 6; i <= 9; i++)
		assert_float_equal(res.sample[2 * (i + 6)], (100 + i) * LSB, 1e-7);
	close_rig(&r);
}

static void test_tacho_gaps(void **state)
{
	struct rig r = open_rig();
	struct result res;
	struct can_frame f;

	(void)state;
	/* tacho on stream channel 1: one accel channel, pulses rendered on channel 1 */
	close_rig(&r);
	r = open_rig();
	r.s->ops->close(r.s);
	close(r.peer);
	{
		int sv[2];

		assert_int_equal(socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0, sv), 0);
		/* what [can] accel_channels = 1 and [tacho] channel = 1 make of the mapping */
		r.s->can.can.accel_channels = 1;
		r.s->can.tacho_channel = 1;
		assert_int_equal(gw_source_can_open_fd(r.s, sv[0], err), 0);
		r.peer = sv[1];
	}
	for (int i = 0; i < 8; i++) {
		int16_t v = (int16_t)(10 * i);

		f = (struct can_frame){ .can_id = 0x100, .len = 7, .data = { (uint8_t)i } };
		memcpy(f.data + 1, &v, 2);
		memcpy(f.data + 3, &v, 2);
		memcpy(f.data + 5, &v, 2);
		send_raw(&r, &f, sizeof f);
	}
	/* tacho events: seq 0 (frame 1, sample 2), seq 3 (2 lost), one referring to an accel
	 * frame never sent (seq 40), one too short */
	f = (struct can_frame){ .can_id = 0x101, .len = 5, .data = { 0, 1, 2, 0, 0x80 } };
	send_raw(&r, &f, sizeof f);
	f = (struct can_frame){ .can_id = 0x101, .len = 5, .data = { 3, 4, 0, 0, 0 } };
	send_raw(&r, &f, sizeof f);
	f = (struct can_frame){ .can_id = 0x101, .len = 5, .data = { 4, 40, 0, 0, 0 } };
	send_raw(&r, &f, sizeof f);
	f = (struct can_frame){ .can_id = 0x101, .len = 4, .data = { 5, 4, 0, 0 } };
	send_raw(&r, &f, sizeof f);
	drain(&r, &res);
	assert_int_equal(res.last, -ENODATA);
	assert_int_equal(res.frames, 24);
	assert_int_equal(r.s->stats.can.tacho_frames, 3);
	assert_int_equal(r.s->stats.can.lost_tacho, 2);
	assert_int_equal(r.s->stats.can.pulses, 2);
	assert_int_equal(r.s->stats.can.unmatched_pulses, 1);
	assert_int_equal(r.s->stats.can.malformed, 1);
	/* accel samples on channel 0 untouched by the tacho rendering */
	for (int i = 0; i < 24; i++)
		assert_float_equal(res.sample[2 * i], 10 * (i / 3) * LSB, 1e-7);
	close_rig(&r);
}

/* A datagram longer than a canfd_frame (a CAN XL frame) arrives cut to 72 bytes with
 * MSG_TRUNC: it is counted in bad_mtu, never decoded as the CAN FD frame of its first bytes. */
static void test_oversize_datagram(void **state)
{
	struct rig r;
	struct result res;
	uint8_t junk[100];

	(void)state;
	r = open_rig();
	memset(junk, 0, sizeof junk);
	junk[0] = 0x00;
	junk[1] = 0x01; /* would be can_id 0x100 read as a frame: the accel id */
	send_raw(&r, junk, sizeof junk);
	send_accel(&r, 0, 5, 5);
	drain(&r, &res);
	assert_int_equal(r.s->stats.bad_mtu, 1);
	assert_int_equal(r.s->stats.can.frames, 1);
	assert_int_equal(res.frames, 1);
	close_rig(&r);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_lengths_ids_errors),
		cmocka_unit_test(test_sequence_gaps),
		cmocka_unit_test(test_tacho_gaps),
		cmocka_unit_test(test_oversize_datagram),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
