/* The daemon's configuration keys: defaults, every type, and bad values with their line. */
#include <errno.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>

#include "conf/config.h"

static struct gw_config cfg;
static char err[GW_ERR_MAX];

static void expect_error(const char *text, const char *message)
{
	if (gw_config_load_string(text, "t.conf", &cfg, err) >= 0)
		fail_msg("accepted:\n%s", text);
	if (!strstr(err, message))
		fail_msg("message '%s' lacks '%s'", err, message);
}

static void test_defaults(void **state)
{
	(void)state;
	assert_int_equal(gw_config_load_string("", "t.conf", &cfg, err), 0);
	assert_string_equal(cfg.daemon.machine, "rig1");
	assert_int_equal(cfg.source.type, GW_SOURCE_REPLAY);
	assert_true(cfg.source.realtime);
	assert_string_equal(cfg.source.device, "default");
	assert_int_equal(cfg.source.rate, 51200);
	assert_int_equal(cfg.source.format, GW_FMT_S32_LE);
	assert_string_equal(cfg.source.interface, "can0");
	assert_string_equal(cfg.publish.endpoint, "tcp://127.0.0.1:5790");
	assert_true(cfg.publish.wait_for_subscriber_s == 0);
	assert_string_equal(cfg.state_directory, "/var/lib/gearwatch");
	assert_string_equal(cfg.baseline_path, "");
	assert_int_equal(cfg.can.accel_id, 0x100);
	assert_int_equal(cfg.n_alarms, 0);
}

static void test_values(void **state)
{
	(void)state;
	assert_int_equal(gw_config_load_string(
		"[daemon]\nmachine = press-7\n"
		"[source]\ntype = candump\npath = /x/a.log\nrealtime = no\ndevice = plughw:1,0\n"
		"rate = 48000\nchannels = 4\nformat = S24_3LE\ninterface = vcan0\nmax_frames = 1000\n"
		"channel_map = config\n"
		"[can]\naccel_id = 0x18FF0001\ntacho_id = none\nbyte_order = big\ntacho_mode = angle\n"
		"[publish]\nendpoint = ipc:///run/gw.sock\nwait_for_subscriber = 2.5\n"
		"[baseline]\npath = /var/lib/gearwatch/baseline.json\n"
		"[state]\ndirectory = /tmp/gw\n", "t.conf", &cfg, err), 0);
	assert_string_equal(cfg.daemon.machine, "press-7");
	assert_int_equal(cfg.source.type, GW_SOURCE_CANDUMP);
	assert_false(cfg.source.realtime);
	assert_string_equal(cfg.source.device, "plughw:1,0");
	assert_int_equal(cfg.source.format, GW_FMT_S24_3LE);
	assert_int_equal(cfg.source.max_frames, 1000);
	assert_int_equal(cfg.source.channel_map, GW_MAP_CONFIG);
	assert_int_equal(cfg.can.accel_id, 0x18FF0001);
	assert_int_equal(cfg.can.tacho_id, -1);
	assert_int_equal(cfg.can.byte_order, GW_BIG_ENDIAN);
	assert_int_equal(cfg.can.tacho_mode, GW_CAN_TACHO_ANGLE);
	assert_true(cfg.publish.wait_for_subscriber_s == 2.5);
	assert_string_equal(cfg.baseline_path, "/var/lib/gearwatch/baseline.json");
	assert_string_equal(cfg.state_directory, "/tmp/gw");
}

static void test_errors(void **state)
{
	(void)state;
	expect_error("[source]\ntype = usb\n", "t.conf:2: type: expected one of replay, alsa, can, "
					      "candump, got 'usb'");
	expect_error("[source]\nrealtime = maybe\n", "t.conf:2: realtime: expected true or false");
	expect_error("[source]\nformat = S8\n", "t.conf:2: format: expected one of S16_LE");
	expect_error("[source]\ninterface = averyveryverylongname\n", "t.conf:2: interface: longer");
	expect_error("[can]\naccel_id = 0x20000000\n", "t.conf:2: accel_id: expected a CAN id");
	expect_error("[can]\naccel_id = -1\n", "t.conf:2: accel_id: expected a CAN id");
	expect_error("[can]\naccel_id = 0x101\n", "t.conf:2: [can]: accel_id and tacho_id must differ");
	expect_error("[daemon]\nmachine = a b\n", "t.conf:2: [daemon] machine: 'a b'");
	expect_error("[publish]\nhwm = 0\n", "t.conf:2: hwm: 0 is out of range");
	expect_error("[source]\nport = 1\n", "t.conf:2: unknown key 'port' in [source]");
	expect_error("[sources]\n", "t.conf:1: unknown section [sources]");
}

/* etc/gearwatch.conf shows every daemon key at its default: the file and the code agree. */
static void test_shipped_defaults(void **state)
{
	const char *src = getenv("GW_SRCDIR");
	struct gw_config def;
	char path[4096];

	(void)state;
	snprintf(path, sizeof path, "%s/etc/gearwatch.conf", src ? src : ".");
	assert_int_equal(gw_config_load(path, &cfg, err), 0);
	gw_config_defaults(&def);
	/* field by field: struct padding is not part of the contract */
#define SAME(f) assert_true(cfg.f == def.f)
#define SAME_STR(f) assert_string_equal(cfg.f, def.f)
	SAME_STR(daemon.machine);
	SAME(source.type), SAME_STR(source.path), SAME(source.realtime), SAME_STR(source.device);
	SAME(source.rate), SAME(source.channels), SAME(source.format), SAME(source.period_frames);
	SAME(source.buffer_frames), SAME_STR(source.interface), SAME(source.block_frames);
	SAME(source.ring_blocks), SAME(source.max_frames), SAME(source.full_scale_v);
	SAME(source.channel_map);
	SAME(can.accel_id), SAME(can.tacho_id), SAME(can.accel_channels), SAME(can.sample_bytes);
	SAME(can.byte_order), SAME(can.lsb_v), SAME(can.tacho_mode), SAME(can.tacho_high_v);
	SAME(can.pulse_width_frames);
	SAME_STR(publish.endpoint), SAME(publish.wait_for_subscriber_s), SAME(publish.hwm);
	SAME(publish.alarm_repeat_s), SAME(publish.status_interval_s);
	assert_string_equal(cfg.baseline_path, def.baseline_path);
	assert_string_equal(cfg.state_directory, def.state_directory);
	assert_int_equal(cfg.n_alarms, 1);
	assert_string_equal(cfg.alarm[0].feature, "ring_a.crest");
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_defaults), cmocka_unit_test(test_values),
		cmocka_unit_test(test_errors), cmocka_unit_test(test_shipped_defaults),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
