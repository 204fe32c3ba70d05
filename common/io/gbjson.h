/* JSON shared by the derived files (signatures, baseline): the gearbox a file was made for,
 * and the check that refuses a file made for another gearbox,
 *   "gearbox": { "sun_teeth": 16, "planet_teeth": 24, "ring_teeth": 65, "planets": 3 },
 * and arrays of numbers in which a non-finite value is null. */
#ifndef GW_GBJSON_H
#define GW_GBJSON_H

#include <jansson.h>

#include "base/err.h"
#include "dsp/kinematics.h"

/* New reference, NULL on allocation failure. */
json_t *gw_gbjson_new(const struct gw_gearbox *g);

/* 0, or -EINVAL with err = "PATH: made for a gearbox with ..., the configuration has ...". */
int gw_gbjson_check(const json_t *root, const struct gw_gearbox *g, const char *path,
		    const char *what, char err[GW_ERR_MAX]);

/* [v0, ...] with null for NaN/inf; new reference, NULL on allocation failure. */
json_t *gw_gbjson_numbers_new(const double *v, size_t n);

/* An array of exactly n numbers or nulls into out (null -> NaN); -EINVAL otherwise. */
int gw_gbjson_numbers_read(const json_t *a, size_t n, double *out);

/* Write root compactly to path, through PATH.tmp fsync'd and renamed over path, so that a
 * reader (or the daemon after a crash mid-write) finds the old file or the new one, never a
 * part; 0, or -EIO with err = "PATH: cannot write the WHAT: ..." (PATH.tmp then removed). */
int gw_gbjson_write(json_t *root, const char *path, const char *what, char err[GW_ERR_MAX]);

#endif
