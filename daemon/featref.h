/* Feature reference values ([baseline] path): named feature values that alarms with
 * over_baseline = true compare against, in dB (20 log10 value / baseline).
 *
 * The file is JSON: either a features message as gearwatchd publishes it (so that
 *   gearwatch subscribe --json --topic features --count 1 > baseline.json
 * on a healthy machine makes one), or any object with a "features" object, or a flat object
 * of names to numbers:
 *   { "features": { "ring_a.rms": 0.82, "ring_a.fm4": 3.1 } }
 * Non-numeric members are ignored. */
#ifndef GW_FEATREF_H
#define GW_FEATREF_H

#include "conf/config.h"

struct gw_featref;

/* -EINVAL with "FILE:LINE: ..." for bad JSON or no numeric member. */
int gw_featref_load(const char *path, struct gw_featref **out, char err[GW_ERR_MAX]);
void gw_featref_free(struct gw_featref *b);

/* 0 and *value, or -ENOENT. */
int gw_featref_get(const struct gw_featref *b, const char *name, double *value);

#endif
