/* The sidecar JSON beside a recording (OUT.wav -> OUT.json): what each channel carries, and
 * when the recording began.
 *
 * Written by `gearwatch simulate`, read by `gearwatch analyze` and the daemon's replay source,
 * so that a recording explains itself without a config. Example:
 *   { "rate": 51200, "condition": "spall", "profile": "steady:890",
 *     "start_time": "2026-12-14T08:00:00.000Z",
 *     "channels": [
 *       { "name": "ring_a", "kind": "accel", "sensitivity_mv_per_g": 101.3, "angle_deg": 0 },
 *       { "name": "tacho", "kind": "tacho", "pulses_per_rev": 1, "shaft": "input",
 *         "threshold_v": 2.5 } ] }
 * "start_time" (optional, ISO 8601) is the wall clock of the first frame: a replay's history
 * rows are dated from it. Unknown extra keys are kept out of the way (ignored) so that newer
 * writers stay readable. */
#ifndef GW_SIDECAR_H
#define GW_SIDECAR_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "base/err.h"
#include "dsp/rig.h"

#define GW_MAX_CHANNELS 64

enum gw_channel_kind { GW_CHANNEL_ACCEL, GW_CHANNEL_TACHO, GW_CHANNEL_OTHER };

struct gw_channel_desc {
	char name[GW_NAME_MAX];
	enum gw_channel_kind kind;
	double sensitivity_mv_per_g;   /* accel */
	double angle_deg;              /* accel, position on the ring */
	int pulses_per_rev;            /* tacho */
	enum gw_shaft shaft;           /* tacho */
	double threshold_v;            /* tacho */
};

struct gw_sidecar {
	double rate;
	char condition[64];
	char profile[256];
	bool has_start;
	int64_t start_ms;              /* "start_time": ms since the epoch of the first frame */
	size_t n_channels;
	struct gw_channel_desc channel[GW_MAX_CHANNELS];
};

/* "rec.wav" -> "rec.json" (any extension replaced; none: ".json" appended). */
int gw_sidecar_path_for(const char *recording, char *out, size_t size);

int gw_sidecar_write(const char *path, const struct gw_sidecar *s, char err[GW_ERR_MAX]);

/* -ENOENT when there is none (not an error for callers that fall back to the config);
 * -EINVAL with "FILE: ..." (or "FILE:LINE: ..." for JSON syntax) for a malformed one. */
int gw_sidecar_read(const char *path, struct gw_sidecar *s, char err[GW_ERR_MAX]);

/* Replace map's sensors and tacho by the sidecar's (channel = position in the file); what the
 * sidecar does not say (the tacho's hysteresis) stays map's. */
int gw_sidecar_apply(const struct gw_sidecar *s, struct gw_chanmap *map, char err[GW_ERR_MAX]);

/* The sidecar describing rig's channels, ordered by channel index (for writers). */
void gw_sidecar_from_rig(const struct gw_rig *rig, double rate, struct gw_sidecar *s);

#endif
