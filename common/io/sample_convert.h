/* Interleaved PCM samples (as ALSA delivers them) to float.
 *
 * Integer formats are scaled so that digital full scale is +/-1.0 (S16_LE / 32768, S24_3LE /
 * 8388608, S32_LE / 2147483648) and then multiplied by scale (volts at full scale); FLOAT_LE
 * is multiplied by scale too. Pure functions, safe on any byte pattern (a NaN or infinite
 * FLOAT_LE sample becomes 0 and is counted). */
#ifndef GW_SAMPLE_CONVERT_H
#define GW_SAMPLE_CONVERT_H

#include <stddef.h>

/* ALSA / file sample formats, named as ALSA spells them ([source] format). */
enum gw_sample_format { GW_FMT_S16_LE, GW_FMT_S24_3LE, GW_FMT_S32_LE, GW_FMT_FLOAT_LE };

/* "S16_LE", ... in enum order, NULL-terminated (the configuration's words for the key). */
extern const char *const gw_sample_format_names[];

/* "S16_LE" etc. <-> enum; parse returns -EINVAL for anything else. */
int gw_sample_format_parse(const char *name, enum gw_sample_format *out);
const char *gw_sample_format_name(enum gw_sample_format f);

/* Bytes per sample of one channel: 2, 3, 4 or 4. */
size_t gw_sample_bytes(enum gw_sample_format fmt);

/* Convert n samples from src (n * gw_sample_bytes(fmt) bytes) into dst; returns the number of
 * non-finite float samples replaced by 0. */
size_t gw_sample_to_float(enum gw_sample_format fmt, const void *src, size_t n, float scale,
			  float *dst);

#endif
