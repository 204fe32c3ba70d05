#include "sample_convert.h"

#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

const char *const gw_sample_format_names[] = { "S16_LE", "S24_3LE", "S32_LE", "FLOAT_LE", NULL };

int gw_sample_format_parse(const char *name, enum gw_sample_format *out)
{
	for (int i = 0; gw_sample_format_names[i]; i++)
		if (strcmp(name, gw_sample_format_names[i]) == 0) {
			*out = (enum gw_sample_format)i;
			return 0;
		}
	return -EINVAL;
}

const char *gw_sample_format_name(enum gw_sample_format f)
{
	return (unsigned)f <= GW_FMT_FLOAT_LE ? gw_sample_format_names[f] : "?";
}

size_t gw_sample_bytes(enum gw_sample_format fmt)
{
	switch (fmt) {
	case GW_FMT_S16_LE:
		return 2;
	case GW_FMT_S24_3LE:
		return 3;
	case GW_FMT_S32_LE:
	case GW_FMT_FLOAT_LE:
		return 4;
	}
	return 4;
}

/* Byte-wise so that the result does not depend on the host's byte order or alignment. */
size_t gw_sample_to_float(enum gw_sample_format fmt, const void *src, size_t n, float scale,
			  float *dst)
{
	const uint8_t *b = src;
	size_t bad = 0;

	switch (fmt) {
	case GW_FMT_S16_LE: {
		const float k = scale / 32768.0f;

		for (size_t i = 0; i < n; i++, b += 2)
			dst[i] = (float)(int16_t)(uint16_t)(b[0] | b[1] << 8) * k;
		break;
	}
	case GW_FMT_S24_3LE: {
		const float k = scale / 8388608.0f;

		for (size_t i = 0; i < n; i++, b += 3) {
			uint32_t u = (uint32_t)b[0] | (uint32_t)b[1] << 8 | (uint32_t)b[2] << 16;
			int32_t v = (int32_t)(u << 8) >> 8; /* sign-extend 24 bits */

			dst[i] = (float)v * k;
		}
		break;
	}
	case GW_FMT_S32_LE: {
		const double k = (double)scale / 2147483648.0;

		for (size_t i = 0; i < n; i++, b += 4) {
			uint32_t u = (uint32_t)b[0] | (uint32_t)b[1] << 8 | (uint32_t)b[2] << 16 |
				     (uint32_t)b[3] << 24;

			dst[i] = (float)((double)(int32_t)u * k);
		}
		break;
	}
	case GW_FMT_FLOAT_LE:
		for (size_t i = 0; i < n; i++, b += 4) {
			uint32_t u = (uint32_t)b[0] | (uint32_t)b[1] << 8 | (uint32_t)b[2] << 16 |
				     (uint32_t)b[3] << 24;
			float f;

			memcpy(&f, &u, sizeof f);
			if (!isfinite(f)) {
				f = 0;
				bad++;
			}
			dst[i] = f * scale;
		}
		break;
	}
	return bad;
}
