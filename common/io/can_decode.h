/* CAN frames -> blocks of interleaved float samples, the daemon's stream format.
 *
 * Frame mapping (configured in [can], documented in etc/gearwatch.conf):
 *
 *   accel_id  sample block. byte 0: sequence counter, +1 per accel frame, wrapping 255 -> 0.
 *             bytes 1..: n sample frames of accel_channels signed integers of sample_bytes
 *             each, in byte_order, channel 0 first; n = (len - 1) / (accel_channels *
 *             sample_bytes), remaining bytes are padding. Value in volts = count * lsb_v.
 *             Accel channel k is stream channel k.
 *             Example (2 channels, 2 bytes, little endian, classic CAN):
 *               100#07E803 18FC 0000  -> seq 7, ch0 = 0x03E8 = 1000, ch1 = 0xFC18 = -1000
 *   tacho_id  one tacho event. byte 0: own sequence counter; byte 1: sequence counter of the
 *             accel frame the event falls in (that frame must be sent first); byte 2: sample
 *             frame index inside that accel frame; bytes 3-4: uint16 in byte_order,
 *               tacho_mode = pulse: fraction of a sample (1/65536) after that sample frame at
 *                                   which the pulse's rising edge occurred;
 *               tacho_mode = angle: encoder angle of the shaft at that sample, 65536 = one
 *                                   revolution (pulses are derived every 1/pulses_per_rev).
 *             Example (pulse): 101#03 07 01 0080 -> event 3 in accel frame 7, sample 1 + 0.5
 *             The tacho becomes a rendered 0 / tacho_high_v pulse train on stream channel
 *             tacho_channel with the rising edge's threshold crossing placed at the event's
 *             sub-sample time (linear interpolation recovers it), pulse_width_frames wide.
 *
 * A jump in the accel sequence counter is a gap: the samples before it leave as a short block,
 * the next block is flagged gap_before and its first_frame skips the lost samples (counted).
 * Error frames (CAN_ERR_FLAG) are counted, bus-off (CAN_ERR_BUSOFF) separately; unknown ids,
 * remote requests and frames too short for their mapping are counted and dropped.
 * No allocation after gw_can_decoder_new(). */
#ifndef GW_CAN_DECODE_H
#define GW_CAN_DECODE_H

#include <linux/can.h>
#include <linux/can/error.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "base/err.h"

/* [can] of the configuration (conf/config.h embeds it; etc/gearwatch.conf documents it).
 * Ids: -1 = none. */
enum gw_can_tacho_mode { GW_CAN_TACHO_PULSE, GW_CAN_TACHO_ANGLE };
enum gw_byte_order { GW_LITTLE_ENDIAN, GW_BIG_ENDIAN };
struct gw_can_cfg {
	int accel_id;
	int tacho_id;
	int accel_channels;          /* samples per sample frame in accel frames */
	int sample_bytes;            /* 2, 3 or 4, signed integers */
	enum gw_byte_order byte_order;
	double lsb_v;                /* volts per count */
	enum gw_can_tacho_mode tacho_mode;
	double tacho_high_v;         /* level of the rendered tacho pulses */
	int pulse_width_frames;      /* width of a rendered pulse */
};

/* The words of the enum keys, in enum order, NULL-terminated. */
extern const char *const gw_can_byte_order_names[];
extern const char *const gw_can_tacho_mode_names[];

/* What [can] must satisfy beyond each key's range: accel_id and tacho_id differ, a sample
 * frame fits a CAN FD frame with its sequence byte. 0, or -EINVAL with ck naming the keys. */
int gw_can_cfg_check(const struct gw_can_cfg *c, struct gw_check *ck);

struct gw_can_map {
	struct gw_can_cfg can;
	int channels;          /* stream channels */
	int tacho_channel;     /* stream channel of the rendered tacho, -1 = none */
	int pulses_per_rev;    /* angle mode */
	double threshold_v;    /* the tacho threshold the rendering is made for */
	int block_frames;
};

struct gw_can_counters {
	uint64_t frames;        /* every frame seen */
	uint64_t accel_frames, tacho_frames;
	uint64_t lost_frames;   /* accel frames missing by sequence counter */
	uint64_t lost_samples;  /* sample frames those carried */
	uint64_t lost_tacho;    /* tacho frames missing by sequence counter */
	uint64_t unknown_ids, remote, malformed;
	uint64_t error_frames, bus_off;
	uint64_t pulses, unmatched_pulses;
};

struct gw_can_decoder;

/* Checks the mapping (-EINVAL with a message in err). */
int gw_can_decoder_new(const struct gw_can_map *map, struct gw_can_decoder **out,
		       char err[GW_ERR_MAX]);
void gw_can_decoder_free(struct gw_can_decoder *d);

/* Decode one frame; fd says whether it came as a canfd_frame. Always consumes it. Returns 1
 * when a block is ready (take it before the next push), 0 otherwise. */
int gw_can_decoder_push(struct gw_can_decoder *d, const struct canfd_frame *f, bool fd);

struct gw_can_block_info {
	uint64_t first_frame;
	uint32_t n_frames;
	bool gap_before;
};

/* Copy the ready block (at most map.block_frames frames, map.channels each) to dst; returns
 * its frame count (0: none ready). With flush, a partial block is taken too (end of input). */
uint32_t gw_can_decoder_take(struct gw_can_decoder *d, float *dst, bool flush,
			     struct gw_can_block_info *info);

/* A gap the caller knows of (socket overrun, reopened interface): cuts the block like a
 * sequence jump and resets the sequence and angle tracking. */
void gw_can_decoder_gap(struct gw_can_decoder *d);

const struct gw_can_counters *gw_can_decoder_counters(const struct gw_can_decoder *d);

#endif
