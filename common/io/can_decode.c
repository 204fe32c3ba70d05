#include "can_decode.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAX_PER_FRAME 64       /* sample frames one CAN FD frame can carry (63 / 1 byte) */
#define PULSE_KEEP 8           /* pulses remembered for rendering across block borders */
#define SEQ_WINDOW 128         /* accel frames a tacho event may refer back to */

struct gw_can_decoder {
	struct gw_can_map map;
	struct gw_can_counters c;
	float *stage;              /* block_frames + MAX_PER_FRAME frames */
	uint32_t staged;           /* frames in stage */
	uint64_t stage_first;      /* stream frame of stage[0] */
	bool stage_gap;
	uint32_t cut;              /* > 0: stage[0..cut) is a finished block */
	uint64_t next_first;       /* after a cut: stream frame of stage[cut] */
	bool next_gap;
	uint64_t stream_end;       /* stream frame after the last sample received */
	bool have_seq, have_tacho_seq;
	uint8_t seq, tacho_seq;
	bool seq_valid[256];
	uint64_t seq_start[256];   /* stream frame of each recent accel frame's first sample */
	uint32_t seq_frames[256];
	double pulse[PULSE_KEEP];  /* rising edges, stream frames, ascending */
	size_t n_pulses;
	bool have_angle;
	double angle_t, angle_rev; /* last encoder reading: time (frames), unwrapped revolutions */
	uint16_t angle_raw;
};

const char *const gw_can_byte_order_names[] = { "little", "big", NULL };
const char *const gw_can_tacho_mode_names[] = { "pulse", "angle", NULL };

int gw_can_cfg_check(const struct gw_can_cfg *c, struct gw_check *ck)
{
	static const char *const ids[] = { "accel_id", "tacho_id", NULL };
	static const char *const frame[] = { "accel_channels", "sample_bytes", NULL };

	if (c->accel_id >= 0 && c->accel_id == c->tacho_id)
		return gw_check_fail(ck, ids, "accel_id and tacho_id must differ");
	if (c->accel_channels * c->sample_bytes > CANFD_MAX_DLEN - 1)
		return gw_check_fail(ck, frame, "%d channels of %d bytes do not fit a CAN FD frame "
				     "(%d data bytes after the sequence byte)", c->accel_channels,
				     c->sample_bytes, CANFD_MAX_DLEN - 1);
	return 0;
}

int gw_can_decoder_new(const struct gw_can_map *map, struct gw_can_decoder **out,
		       char err[GW_ERR_MAX])
{
	const struct gw_can_cfg *c = &map->can;
	struct gw_can_decoder *d;

	if (c->accel_id < 0) {
		snprintf(err, GW_ERR_MAX, "[can] accel_id: required for a CAN source");
		return -EINVAL;
	}
	if (c->accel_channels * c->sample_bytes > CANFD_MAX_DLEN - 1) {
		snprintf(err, GW_ERR_MAX, "[can]: %d channels of %d bytes do not fit a CAN FD frame",
			 c->accel_channels, c->sample_bytes);
		return -EINVAL;
	}
	if (c->accel_channels > map->channels) {
		snprintf(err, GW_ERR_MAX, "[can] accel_channels %d exceeds [source] channels %d",
			 c->accel_channels, map->channels);
		return -EINVAL;
	}
	if (map->tacho_channel >= 0 && c->tacho_id >= 0 &&
	    (map->tacho_channel < c->accel_channels || map->tacho_channel >= map->channels)) {
		snprintf(err, GW_ERR_MAX, "[tacho] channel %d: a CAN tacho needs a stream channel "
			 "after the %d accel channels and below [source] channels %d",
			 map->tacho_channel, c->accel_channels, map->channels);
		return -EINVAL;
	}
	if (map->block_frames < 1 || map->pulses_per_rev < 1) {
		snprintf(err, GW_ERR_MAX, "[can]: block_frames and pulses_per_rev must be >= 1");
		return -EINVAL;
	}
	d = calloc(1, sizeof *d);
	if (!d)
		return -ENOMEM;
	d->map = *map;
	d->stage = calloc(((size_t)map->block_frames + MAX_PER_FRAME) * (size_t)map->channels,
			  sizeof *d->stage);
	if (!d->stage) {
		free(d);
		return -ENOMEM;
	}
	*out = d;
	return 0;
}

void gw_can_decoder_free(struct gw_can_decoder *d)
{
	if (!d)
		return;
	free(d->stage);
	free(d);
}

const struct gw_can_counters *gw_can_decoder_counters(const struct gw_can_decoder *d)
{
	return &d->c;
}

static uint32_t get_uint(const uint8_t *b, int n, bool big)
{
	uint32_t v = 0;

	for (int i = 0; i < n; i++)
		v |= (uint32_t)b[big ? n - 1 - i : i] << (8 * i);
	return v;
}

static int32_t get_int(const uint8_t *b, int n, bool big)
{
	uint32_t u = get_uint(b, n, big);
	int shift = 32 - 8 * n;

	return shift ? (int32_t)(u << shift) >> shift : (int32_t)u;
}

/* Mark stage[0..staged) finished; what follows starts at next_first. */
static void cut_block(struct gw_can_decoder *d, uint64_t next_first, bool gap)
{
	d->cut = d->staged;
	d->next_first = next_first;
	d->next_gap = gap;
}

static void reset_tracking(struct gw_can_decoder *d)
{
	d->have_seq = false;
	d->have_tacho_seq = false;
	d->have_angle = false;
	memset(d->seq_valid, 0, sizeof d->seq_valid);
}

void gw_can_decoder_gap(struct gw_can_decoder *d)
{
	reset_tracking(d);
	if (d->cut)
		return;
	if (d->staged)
		cut_block(d, d->stream_end, true);
	else
		d->stage_gap = true;
}

static void add_pulse(struct gw_can_decoder *d, double t)
{
	/* a pulse whose rising edge is in a block already taken cannot be rendered any more */
	if (t < (double)d->stage_first || (d->n_pulses && t <= d->pulse[d->n_pulses - 1])) {
		d->c.unmatched_pulses++;
		return;
	}
	if (d->n_pulses == PULSE_KEEP) {
		memmove(d->pulse, d->pulse + 1, (PULSE_KEEP - 1) * sizeof d->pulse[0]);
		d->n_pulses--;
	}
	d->pulse[d->n_pulses++] = t;
	d->c.pulses++;
}

static void accel_frame(struct gw_can_decoder *d, const struct canfd_frame *f)
{
	const struct gw_can_cfg *c = &d->map.can;
	const int per = c->accel_channels * c->sample_bytes;
	const uint32_t n = f->len > 1 ? (uint32_t)((f->len - 1) / per) : 0;
	const bool big = c->byte_order == GW_BIG_ENDIAN;

	if (n == 0) {
		d->c.malformed++;
		return;
	}
	d->c.accel_frames++;
	uint8_t seq = f->data[0];

	if (d->have_seq && seq != (uint8_t)(d->seq + 1)) {
		uint8_t lost = (uint8_t)(seq - d->seq - 1);

		d->c.lost_frames += lost;
		d->c.lost_samples += (uint64_t)lost * n;
		d->stream_end += (uint64_t)lost * n;
		d->have_angle = false;
		if (d->staged)
			cut_block(d, d->stream_end, true);
		else
			d->stage_gap = true;
		/* frames of the old sequence must not be matched by tacho events any more */
		memset(d->seq_valid, 0, sizeof d->seq_valid);
	}
	d->have_seq = true;
	d->seq = seq;
	if (d->staged == 0 && !d->cut)
		d->stage_first = d->stream_end;
	d->seq_valid[seq] = true;
	d->seq_start[seq] = d->stream_end;
	d->seq_frames[seq] = n;
	/* a seq 128 frames back is ambiguous once the counter wraps: forget it */
	d->seq_valid[(uint8_t)(seq - SEQ_WINDOW)] = false;

	float *dst = d->stage + (size_t)d->staged * (size_t)d->map.channels;
	const uint8_t *src = f->data + 1;

	for (uint32_t i = 0; i < n; i++) {
		for (int ch = 0; ch < d->map.channels; ch++)
			dst[ch] = 0;
		for (int ch = 0; ch < c->accel_channels; ch++, src += c->sample_bytes)
			dst[ch] = (float)(get_int(src, c->sample_bytes, big) * c->lsb_v);
		dst += d->map.channels;
	}
	d->staged += n;
	d->stream_end += n;
	if (!d->cut && d->staged >= (uint32_t)d->map.block_frames) {
		d->cut = (uint32_t)d->map.block_frames;
		d->next_first = d->stage_first + d->cut;
		d->next_gap = false;
	}
}

static void tacho_frame(struct gw_can_decoder *d, const struct canfd_frame *f)
{
	const bool big = d->map.can.byte_order == GW_BIG_ENDIAN;

	if (f->len < 5) {
		d->c.malformed++;
		return;
	}
	d->c.tacho_frames++;
	if (d->have_tacho_seq && f->data[0] != (uint8_t)(d->tacho_seq + 1)) {
		d->c.lost_tacho += (uint8_t)(f->data[0] - d->tacho_seq - 1);
		d->have_angle = false;
	}
	d->have_tacho_seq = true;
	d->tacho_seq = f->data[0];

	const uint8_t ref = f->data[1], idx = f->data[2];
	const uint16_t value = (uint16_t)get_uint(f->data + 3, 2, big);

	if (!d->seq_valid[ref] || idx >= d->seq_frames[ref] ||
	    (uint8_t)(d->seq - ref) >= SEQ_WINDOW) {
		d->c.unmatched_pulses++;
		d->have_angle = false;
		return;
	}
	const double t = (double)(d->seq_start[ref] + idx);

	if (d->map.can.tacho_mode == GW_CAN_TACHO_PULSE) {
		add_pulse(d, t + value / 65536.0);
		return;
	}
	/* angle: unwrap the 16-bit reading (shortest way round), emit a pulse at every multiple
	 * of 1 / pulses_per_rev crossed since the previous reading, linear in time between */
	if (d->have_angle && t > d->angle_t) {
		const double rev = d->angle_rev + (int16_t)(uint16_t)(value - d->angle_raw) / 65536.0;
		const double ppr = d->map.pulses_per_rev;

		const int64_t last = (int64_t)floor(rev * ppr);

		for (int64_t k = (int64_t)floor(d->angle_rev * ppr) + 1; k <= last; k++) {
			const double a = (double)k / ppr;

			add_pulse(d, d->angle_t + (a - d->angle_rev) / (rev - d->angle_rev) *
					      (t - d->angle_t));
		}
		d->angle_rev = rev;
	} else {
		d->angle_rev = value / 65536.0;
	}
	d->have_angle = true;
	d->angle_t = t;
	d->angle_raw = value;
}

int gw_can_decoder_push(struct gw_can_decoder *d, const struct canfd_frame *f, bool fd)
{
	const canid_t id = f->can_id;

	d->c.frames++;
	if (id & CAN_ERR_FLAG) {
		d->c.error_frames++;
		if (id & CAN_ERR_BUSOFF)
			d->c.bus_off++;
		return d->cut > 0;
	}
	if (id & CAN_RTR_FLAG) {
		d->c.remote++;
		return d->cut > 0;
	}
	if (f->len > (fd ? CANFD_MAX_DLEN : CAN_MAX_DLEN)) {
		d->c.malformed++;
		return d->cut > 0;
	}
	const int32_t bare = (int32_t)(id & ((id & CAN_EFF_FLAG) ? CAN_EFF_MASK : CAN_SFF_MASK));

	if (bare == d->map.can.accel_id) {
		if (d->cut) {
			/* the caller did not take the ready block: nowhere to put the samples */
			d->c.lost_samples++;
			return 1;
		}
		accel_frame(d, f);
	} else if (bare == d->map.can.tacho_id) {
		tacho_frame(d, f);
	} else {
		d->c.unknown_ids++;
	}
	return d->cut > 0;
}

/* Draw the pulses over the block [first, first + n): 0 V low, high_v for pulse_width frames,
 * the edge sample chosen so that linear interpolation crosses threshold_v at the pulse time. */
static void render_tacho(const struct gw_can_decoder *d, float *buf, uint64_t first, uint32_t n)
{
	const int ch = d->map.tacho_channel, stride = d->map.channels;
	const double hi = d->map.can.tacho_high_v, thr = d->map.threshold_v;
	const int64_t width = d->map.can.pulse_width_frames;

	for (size_t p = 0; p < d->n_pulses; p++) {
		const double t = d->pulse[p] - (double)first;
		const int64_t k0 = (int64_t)floor(t);
		const double f = t - (double)k0;

		for (int64_t k = k0; k <= k0 + 1 + width; k++) {
			double v;

			if (k < 0 || k >= (int64_t)n)
				continue;
			if (k == k0)
				v = f == 0 ? hi : (thr - f * hi > 0 ? (thr - f * hi) / (1 - f) : 0);
			else if (k == k0 + 1)
				v = (f > 0 && thr - f * hi <= 0) ? thr / f : hi;
			else if (k <= k0 + width)
				v = hi;
			else
				v = 0;
			buf[(size_t)k * (size_t)stride + (size_t)ch] = (float)v;
		}
	}
}

uint32_t gw_can_decoder_take(struct gw_can_decoder *d, float *dst, bool flush,
			     struct gw_can_block_info *info)
{
	const size_t stride = (size_t)d->map.channels;
	uint32_t n = d->cut;

	if (!n && flush && d->staged) {
		cut_block(d, d->stream_end, false);
		n = d->cut;
	}
	if (!n)
		return 0;
	memcpy(dst, d->stage, (size_t)n * stride * sizeof *dst);
	if (d->map.tacho_channel >= 0 && d->map.can.tacho_id >= 0)
		render_tacho(d, dst, d->stage_first, n);
	info->first_frame = d->stage_first;
	info->n_frames = n;
	info->gap_before = d->stage_gap;

	memmove(d->stage, d->stage + (size_t)n * stride,
		(size_t)(d->staged - n) * stride * sizeof *dst);
	d->staged -= n;
	d->stage_first = d->next_first;
	d->stage_gap = d->next_gap;
	d->cut = 0;
	/* a full stage may hold a second complete block after a cut */
	if (d->staged >= (uint32_t)d->map.block_frames) {
		d->cut = (uint32_t)d->map.block_frames;
		d->next_first = d->stage_first + d->cut;
		d->next_gap = false;
	}
	/* keep only pulses that can still reach the remaining stream */
	size_t keep = 0;

	for (size_t p = 0; p < d->n_pulses; p++)
		if (d->pulse[p] + d->map.can.pulse_width_frames + 2 >= (double)d->stage_first)
			d->pulse[keep++] = d->pulse[p];
	d->n_pulses = keep;
	return n;
}
