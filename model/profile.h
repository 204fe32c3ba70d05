/* Speed profiles of the input shaft: steady, linear ramp, or a table read from a CSV file.
 *
 * Specs (as given to `gearwatch simulate --profile`):
 *   steady:RPM                 constant speed
 *   ramp:RPM0:RPM1:SECONDS     linear from RPM0 at t = 0 to RPM1 at SECONDS, then RPM1
 *   csv:FILE                   rows "time_s,rpm" (an optional non-numeric header line,
 *                              '#' comments and blank lines allowed), times >= 0 strictly
 *                              increasing; linear between rows, held before the first and
 *                              after the last; e.g.
 *                                time_s,rpm
 *                                0,0
 *                                10,1000
 * Speeds are in rpm, 0..100000 (no reversal). The angle is the exact integral of the
 * piecewise-linear speed, so mesh phases stay consistent over long run-ups. */
#ifndef GW_PROFILE_H
#define GW_PROFILE_H

#include <stddef.h>

#include "conf/config.h"

struct gw_profile;

/* 0, or -EINVAL / -ENOENT... with err = "what was expected" (CSV: "FILE:LINE: ..."). */
int gw_profile_parse(const char *spec, struct gw_profile **out, char err[GW_ERR_MAX]);
void gw_profile_free(struct gw_profile *p);

const char *gw_profile_spec(const struct gw_profile *p);
/* The profile's own length: ramp SECONDS, CSV last time, 0 for steady. */
double gw_profile_natural_duration_s(const struct gw_profile *p);
double gw_profile_rpm(const struct gw_profile *p, double t_s);
double gw_profile_max_rpm(const struct gw_profile *p);
/* Input shaft revolutions turned since t = 0. cursor: the caller's segment hint (start 0),
 * makes increasing-time queries O(1). */
double gw_profile_revs(const struct gw_profile *p, double t_s, size_t *cursor);

#endif
