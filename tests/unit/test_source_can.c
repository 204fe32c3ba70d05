/* The CAN driver's frame reader on a socketpair(AF_UNIX, SOCK_SEQPACKET) carrying
 * struct can_frame and struct canfd_frame as a CAN_RAW socket would (this kernel has no
 * AF_CAN): blocks, lost frames, unknown ids, error frames, a wrong-size read, end of stream. */
#include <errno.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>
#include <cmocka.h>

#include "source.h"

#define BLOCK 64
#define CH 3

static int peer;

static void send_classic(uint8_t seq, int16_t v)
{
	struct can_frame f = { .can_id = 0x100, .len = 8 };

	f.data[0] = seq;
	f.data[1] = (uint8_t)((uint16_t)v & 0xff);
	f.data[2] = (uint8_t)((uint16_t)v >> 8);
	assert_int_equal(write(peer, &f, sizeof f), CAN_MTU);
}

static void send_fd(uint8_t seq, int16_t v)
{
	struct canfd_frame f = { .can_id = 0x100, .len = 64, .flags = CANFD_BRS };

	f.data[0] = seq;
	for (int i = 0; i < 15; i++) {
		f.data[1 + 4 * i] = (uint8_t)((uint16_t)v & 0xff);
		f.data[2 + 4 * i] = (uint8_t)((uint16_t)v >> 8);
	}
	assert_int_equal(write(peer, &f, sizeof f), CANFD_MTU);
}

static void open_pair(struct gw_source *s)
{
	int sv[2];
	char err[GW_ERR_MAX] = "";
	struct gw_config cfg;

	gw_config_defaults(&cfg);
	cfg.source.type = GW_SOURCE_CAN;
	cfg.source.channels = CH;
	cfg.source.rate = 10000;
	cfg.source.block_frames = BLOCK;
	cfg.has_tacho = true;
	cfg.tacho.channel = 2;
	gw_source_init(s, &cfg);
	assert_ptr_equal(s->ops, &gw_source_can_ops);
	assert_int_equal(socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0, sv), 0);
	peer = sv[1];
	if (gw_source_can_open_fd(s, sv[0], err) < 0)
		fail_msg("%s", err);
}

static void test_frames(void **state)
{
	struct gw_source s;
	float data[BLOCK * CH];
	struct gw_block b = { .capacity = BLOCK, .channels = CH, .data = data };
	struct can_frame unknown = { .can_id = 0x321, .len = 2 };
	struct can_frame error = { .can_id = CAN_ERR_FLAG | CAN_ERR_BUSOFF, .len = 8 };
	char junk[20] = { 0 };

	(void)state;
	open_pair(&s);
	assert_int_equal(s.ops->read(&s, &b), 0); /* nothing yet: would block */
	for (int i = 0; i < 40; i++)
		send_classic((uint8_t)i, (int16_t)(100 + i));
	assert_int_equal(write(peer, &unknown, sizeof unknown), CAN_MTU);
	assert_int_equal(write(peer, &error, sizeof error), CAN_MTU);
	assert_int_equal(write(peer, junk, sizeof junk), (ssize_t)sizeof junk);
	send_fd(40, 7);  /* 15 frames: 55 in all */
	send_fd(43, 8);  /* 2 frames lost: 30 samples */
	assert_int_equal(s.ops->read(&s, &b), 1);
	assert_int_equal(b.n_frames, 55);
	assert_int_equal(b.first_frame, 0);
	assert_float_equal(data[0], 100 * s.can.can.lsb_v, 1e-9);
	assert_float_equal(data[39 * CH], 139 * s.can.can.lsb_v, 1e-9);
	assert_float_equal(data[54 * CH], 7 * s.can.can.lsb_v, 1e-9);
	close(peer); /* end of stream: the staged frames of the last FD frame come out */
	b.n_frames = 0;
	assert_int_equal(s.ops->read(&s, &b), -ENODATA);
	assert_int_equal(b.n_frames, 15);
	assert_int_equal(b.first_frame, 55 + 30);
	assert_true(b.gap_before);
	assert_int_equal(s.stats.can.frames, 44);
	assert_int_equal(s.stats.can.accel_frames, 42);
	assert_int_equal(s.stats.can.unknown_ids, 1);
	assert_int_equal(s.stats.can.error_frames, 1);
	assert_int_equal(s.stats.can.bus_off, 1);
	assert_int_equal(s.stats.can.lost_frames, 2);
	assert_int_equal(s.stats.can.lost_samples, 30);
	assert_int_equal(s.stats.bad_mtu, 1);
	s.ops->close(&s);
}

static void test_poll_fd(void **state)
{
	struct gw_source s;
	struct pollfd p[2];

	(void)state;
	open_pair(&s);
	assert_int_equal(s.ops->poll_fds(&s, p, 2), 1);
	assert_int_equal(poll(p, 1, 0), 0);
	send_classic(0, 1);
	assert_int_equal(poll(p, 1, 0), 1);
	close(peer);
	s.ops->close(&s);
}

/* Without AF_CAN the real socket cannot be made: a precise error, no crash. */
static void test_no_can_socket(void **state)
{
	struct gw_source s;
	struct gw_config cfg;
	char err[GW_ERR_MAX] = "";

	(void)state;
	gw_config_defaults(&cfg);
	cfg.source.type = GW_SOURCE_CAN;
	snprintf(cfg.path, sizeof cfg.path, "t.conf");
	snprintf(cfg.source.interface, sizeof cfg.source.interface, "nosuch0");
	gw_source_init(&s, &cfg);
	if (s.ops->open(&s, err) == 0) {
		s.ops->close(&s);
		fail_msg("opened a CAN interface that does not exist");
	}
	assert_non_null(strstr(err, "t.conf: "));
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_frames), cmocka_unit_test(test_poll_fd),
		cmocka_unit_test(test_no_can_socket),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
