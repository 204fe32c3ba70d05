#include "gbjson.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

json_t *gw_gbjson_new(const struct gw_gearbox *g)
{
	return json_pack("{s:i, s:i, s:i, s:i}", "sun_teeth", g->zs, "planet_teeth", g->zp,
			 "ring_teeth", g->zr, "planets", g->n_planets);
}

int gw_gbjson_check(const json_t *root, const struct gw_gearbox *g, const char *path,
		    const char *what, char err[GW_ERR_MAX])
{
	json_t *gb = json_object_get(root, "gearbox");
	json_int_t zs = -1, zp = -1, zr = -1, n = -1;

	if (!json_is_object(gb) || json_unpack(gb, "{s:I, s:I, s:I, s:I}", "sun_teeth", &zs,
					       "planet_teeth", &zp, "ring_teeth", &zr,
					       "planets", &n) < 0) {
		snprintf(err, GW_ERR_MAX, "%.300s: %s: expected a \"gearbox\" object with sun_teeth, "
			 "planet_teeth, ring_teeth and planets", path, what);
		return -EINVAL;
	}
	if (zs != g->zs || zp != g->zp || zr != g->zr || n != g->n_planets) {
		snprintf(err, GW_ERR_MAX, "%.300s: %s made for another gearbox (sun %lld, planets "
			 "%lld x %lld teeth, ring %lld); the configuration has sun %d, planets %d x %d "
			 "teeth, ring %d: make the file again for this gearbox", path, what,
			 (long long)zs, (long long)n, (long long)zp, (long long)zr, g->zs,
			 g->n_planets, g->zp, g->zr);
		return -EINVAL;
	}
	return 0;
}

json_t *gw_gbjson_numbers_new(const double *v, size_t n)
{
	json_t *a = json_array();

	for (size_t i = 0; a && i < n; i++)
		json_array_append_new(a, isfinite(v[i]) ? json_real(v[i]) : json_null());
	return a;
}

int gw_gbjson_numbers_read(const json_t *a, size_t n, double *out)
{
	if (!json_is_array(a) || json_array_size(a) != n)
		return -EINVAL;
	for (size_t i = 0; i < n; i++) {
		const json_t *v = json_array_get(a, i);

		if (json_is_null(v))
			out[i] = NAN;
		else if (json_is_number(v))
			out[i] = json_number_value(v);
		else
			return -EINVAL;
	}
	return 0;
}

int gw_gbjson_write(json_t *root, const char *path, const char *what, char err[GW_ERR_MAX])
{
	char tmp[4200];
	FILE *f;
	int e = 0;

	if ((size_t)snprintf(tmp, sizeof tmp, "%s.tmp", path) >= sizeof tmp) {
		snprintf(err, GW_ERR_MAX, "%.300s: cannot write the %s: %s", path, what,
			 strerror(ENAMETOOLONG));
		return -EIO;
	}
	errno = 0;
	f = fopen(tmp, "we");
	if (!f) {
		e = errno;
	} else {
		if (json_dumpf(root, f, JSON_COMPACT | JSON_REAL_PRECISION(6)) < 0 ||
		    fflush(f) != 0 || fsync(fileno(f)) < 0)
			e = errno ? errno : EIO;
		if (fclose(f) != 0 && !e)
			e = errno ? errno : EIO;
		if (!e && rename(tmp, path) < 0)
			e = errno;
		if (e)
			unlink(tmp);
	}
	if (e) {
		snprintf(err, GW_ERR_MAX, "%.300s: cannot write the %s: %s", path, what,
			 strerror(e));
		return -EIO;
	}
	return 0;
}
