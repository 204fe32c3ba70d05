/* Event capture (transient capture): the raw samples from pre_s before an alarm to post_s
 * after it, written as a float WAV with its sidecar JSON into the state directory, so the
 * evidence of an alarm is never lost.
 *
 * Every acquisition block goes through gw_capture_frames: it is copied into a pre-trigger
 * ring (allocated once; no allocation per block) and, while a capture is open, appended to
 * its file. gw_capture_trigger writes the ring (oldest first) and keeps the file open for
 * post_s more seconds of stream. Files are "capture-YYYYMMDDTHHMMSSZ-N.wav" + ".json"; before
 * a new one, the oldest captures are deleted until the new one fits [capture] quota_mb with
 * those left. While it is written the WAV is "...wav.part"; closed, its sidecar is written
 * and it is renamed to its name: a .wav is always complete, with its .json. */
#ifndef GW_CAPTURE_H
#define GW_CAPTURE_H

#include <stddef.h>

#include "conf/config.h"

struct gw_capture;

/* eff: the effective configuration (channel map for the sidecar). -EINVAL, -ENOMEM. */
int gw_capture_new(const struct gw_config *eff, double rate_hz, int channels,
		   struct gw_capture **out, char err[GW_ERR_MAX]);
void gw_capture_free(struct gw_capture *c);

void gw_capture_frames(struct gw_capture *c, const float *data, size_t frames);

/* Start a capture; path receives the WAV's path. -EBUSY while one is being written (path:
 * that one), -EDQUOT when one capture exceeds the quota, other negative errno with err. */
int gw_capture_trigger(struct gw_capture *c, char *path, size_t size, char err[GW_ERR_MAX]);

/* Captures written since start, and bytes of captures now in the directory. */
unsigned gw_capture_count(const struct gw_capture *c);
double gw_capture_dir_bytes(const struct gw_capture *c);

/* Captures that failed (cannot create, a write cut short: a full disk); such a capture is
 * deleted with its sidecar and the stream goes on. The last failure's message ("" none). */
unsigned gw_capture_errors(const struct gw_capture *c);
const char *gw_capture_last_error(const struct gw_capture *c);

#endif
