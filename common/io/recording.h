/* A recording on disk (any file libsndfile reads: WAV, RF64, FLAC, ...) read as volts, and
 * the channel map that goes with it.
 *
 * Conventions shared by gearwatchd's replay source and every command that reads a recording:
 * float files hold volts; integer files are read as +/-1.0 at digital full scale times
 * full_scale_v ([source] full_scale_v). A non-finite sample (NaN, infinity) would poison
 * every feature of its block: it is read as 0 and counted. The channel map comes from the
 * sidecar JSON beside the file (rec.wav -> rec.json, common/io/sidecar.h) or the config.
 * Functions return 0 or a negative errno with a message "FILE: ..." in err; nothing prints. */
#ifndef GW_RECORDING_H
#define GW_RECORDING_H

#include <stdbool.h>
#include <stdint.h>

#include "base/err.h"
#include "dsp/rig.h"

struct gw_recording;

struct gw_recording_info {
	char path[4096];
	int rate_hz;
	int channels;
	int64_t frames;
	bool is_float;               /* volts as stored; integer files are scaled */
	/* after gw_recording_map: the sidecar the map came from, "" when the config's */
	char sidecar[4096];
	char condition[64];          /* the sidecar's, "" when unknown */
};

/* -EINVAL ("FILE: cannot read as a recording: ...") when libsndfile refuses the file. */
int gw_recording_open(const char *path, double full_scale_v, struct gw_recording **out,
		      char err[GW_ERR_MAX]);

/* Where a recording's channel map comes from ([source] channel_map). */
enum gw_channel_map { GW_MAP_AUTO, GW_MAP_CONFIG, GW_MAP_SIDECAR };

/* Resolve map (the configuration's, on entry) for this recording. GW_MAP_CONFIG keeps map;
 * GW_MAP_AUTO takes the sidecar's map when there is one (a malformed one is an error, only a
 * missing one falls back); GW_MAP_SIDECAR requires it (-ENOENT). A sidecar whose rate or
 * channel count disagrees with the file is refused (-EINVAL). */
int gw_recording_map(struct gw_recording *rec, enum gw_channel_map mode, struct gw_chanmap *map,
		     char err[GW_ERR_MAX]);

/* map names an accelerometer and a tacho, all on channels the file has (-EINVAL). from: the
 * file the map came from when no sidecar did (the configuration), for the message. */
int gw_recording_check_map(const struct gw_recording *rec, const struct gw_chanmap *map,
			   const char *from, char err[GW_ERR_MAX]);

const struct gw_recording_info *gw_recording_info(const struct gw_recording *rec);

/* Up to n_frames frames of volts into volts[n_frames * channels]: frames read, 0 at the end,
 * -EIO on a read error. Non-finite samples become 0 and are added to *bad_samples. */
int64_t gw_recording_read(struct gw_recording *rec, float *volts, int64_t n_frames,
			  uint64_t *bad_samples, char err[GW_ERR_MAX]);

int gw_recording_seek(struct gw_recording *rec, int64_t frame);

/* When the recording began, in ms since the epoch, and where that came from (*from, static
 * text): its sidecar's "start_time" ("sidecar start_time"), else the file's modification time
 * less its duration ("file time": a recorder finishes a file when it stops). -EINVAL with err
 * for a sidecar that cannot be read. */
int gw_recording_start_ms(const struct gw_recording *rec, int64_t *ms, const char **from,
			  char err[GW_ERR_MAX]);

void gw_recording_close(struct gw_recording *rec);

#endif
