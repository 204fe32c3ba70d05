/* The gearbox a derived file (signatures, baseline) was made for, as JSON, and the check that
 * refuses a file made for another gearbox:
 *   "gearbox": { "sun_teeth": 16, "planet_teeth": 24, "ring_teeth": 65, "planets": 3 } */
#ifndef GW_GBJSON_H
#define GW_GBJSON_H

#include <jansson.h>

#include "config.h"

/* New reference, NULL on allocation failure. */
json_t *gw_gbjson_new(const struct gw_gearbox *g);

/* 0, or -EINVAL with err = "PATH: made for a gearbox with ..., the configuration has ...". */
int gw_gbjson_check(const json_t *root, const struct gw_gearbox *g, const char *path,
		    const char *what, char err[GW_ERR_MAX]);

#endif
