/* libFuzzer target: the CAN frame decoder (gw_can_decoder_*).
 *
 * Input layout (so that the fuzzer controls the mapping as well as the frames):
 *   byte 0  bits 0-1 accel_channels - 1, bits 2-3 sample_bytes - 2 (3 -> 4 bytes),
 *           bit 4 big endian, bit 5 angle mode, bit 6 no tacho channel
 *   byte 1  block_frames - 1 (small blocks stress the cuts)
 *   byte 2  bits 0-3 pulses_per_rev - 1, bits 4-5 extra stream channels after the tacho
 *   byte 3  bits 0-3 pulse_width_frames - 1
 *   then frames: a control byte (bit 0 CAN FD, bits 1-2: 0 accel id, 1 tacho id, 2 any id
 *   from the next 4 bytes, 3 error frame; bit 3 extended id, bit 4 remote request, bit 5
 *   do not take a ready block now), a length byte (not clamped: bad lengths are part of
 *   the test), then min(length, 64) data bytes.
 * Checks: blocks never exceed block_frames, first_frame never goes back, a block without
 * gap_before starts where the previous one ended, every sample is finite. */
#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "conf/config.h"
#include "io/can_decode.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

struct checker {
	float *buf;
	uint32_t block_frames;
	int channels;
	bool have_prev;
	uint64_t prev_end;
	uint64_t frames_out;
};

static void take(struct gw_can_decoder *d, struct checker *c, bool flush)
{
	struct gw_can_block_info info;
	uint32_t n;

	while ((n = gw_can_decoder_take(d, c->buf, flush, &info)) > 0) {
		if (n > c->block_frames || info.n_frames != n)
			abort();
		if (c->have_prev && info.first_frame < c->prev_end)
			abort();
		if (c->have_prev && !info.gap_before && info.first_frame != c->prev_end)
			abort();
		for (size_t i = 0; i < (size_t)n * (size_t)c->channels; i++)
			if (!isfinite(c->buf[i]))
				abort();
		c->have_prev = true;
		c->prev_end = info.first_frame + n;
		c->frames_out += n;
	}
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	struct gw_config cfg_defaults;
	struct gw_can_map map;
	struct gw_can_decoder *d;
	struct checker c = { 0 };
	char err[GW_ERR_MAX];
	size_t pos = 4;

	if (size < 4)
		return 0;
	gw_config_defaults(&cfg_defaults);
	memset(&map, 0, sizeof map);
	map.can = cfg_defaults.can;
	map.can.accel_channels = (data[0] & 3) + 1;
	map.can.sample_bytes = ((data[0] >> 2) & 3) == 3 ? 4 : ((data[0] >> 2) & 3) + 2;
	map.can.byte_order = (data[0] & 0x10) ? GW_BIG_ENDIAN : GW_LITTLE_ENDIAN;
	map.can.tacho_mode = (data[0] & 0x20) ? GW_CAN_TACHO_ANGLE : GW_CAN_TACHO_PULSE;
	map.block_frames = data[1] + 1;
	map.pulses_per_rev = (data[2] & 15) + 1;
	map.can.pulse_width_frames = (data[3] & 15) + 1;
	map.tacho_channel = (data[0] & 0x40) ? -1 : map.can.accel_channels;
	map.channels = map.can.accel_channels + 1 + ((data[2] >> 4) & 3);
	map.threshold_v = cfg_defaults.tacho.threshold_v;
	if (gw_can_decoder_new(&map, &d, err) < 0)
		abort(); /* every mapping above is valid */
	c.block_frames = (uint32_t)map.block_frames;
	c.channels = map.channels;
	c.buf = malloc((size_t)map.block_frames * (size_t)map.channels * sizeof *c.buf);
	if (!c.buf)
		abort();

	while (pos + 2 <= size) {
		struct canfd_frame f;
		const uint8_t ctl = data[pos], len = data[pos + 1];
		const bool fd = ctl & 1;
		size_t n;

		pos += 2;
		memset(&f, 0, sizeof f);
		switch ((ctl >> 1) & 3) {
		case 0:
			f.can_id = (canid_t)map.can.accel_id;
			break;
		case 1:
			f.can_id = (canid_t)map.can.tacho_id;
			break;
		case 2:
			if (pos + 4 > size)
				goto out;
			memcpy(&f.can_id, data + pos, 4);
			pos += 4;
			break;
		case 3:
			f.can_id = CAN_ERR_FLAG | ((ctl & 0x80) ? CAN_ERR_BUSOFF : CAN_ERR_CRTL);
			break;
		}
		if (ctl & 0x08)
			f.can_id |= CAN_EFF_FLAG;
		if (ctl & 0x10)
			f.can_id |= CAN_RTR_FLAG;
		f.len = len;
		n = len < CANFD_MAX_DLEN ? len : CANFD_MAX_DLEN;
		if (n > size - pos)
			n = size - pos;
		memcpy(f.data, data + pos, n);
		pos += n;
		if (gw_can_decoder_push(d, &f, fd) == 1 && !(ctl & 0x20))
			take(d, &c, false);
	}
out:
	take(d, &c, true);
	gw_can_decoder_free(d);
	free(c.buf);
	return 0;
}
