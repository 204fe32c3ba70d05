/* libFuzzer target: the recording sidecar JSON reader (gw_sidecar_read, gw_sidecar_apply).
 *
 * The reader takes a path, so each input is written to one file in /dev/shm (memory, no
 * disk wear) created once per process. An accepted sidecar must keep its promises: 1 to
 * GW_MAX_CHANNELS channels, a rate in (0, 1e7], positive sensitivities, names that fit; and
 * applying it must give a config whose channels point inside the recording. */
#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "io/sidecar.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static char path[64];

static void remove_file(void)
{
	unlink(path);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	static struct gw_sidecar *s;
	static struct gw_chanmap *map;
	char err[GW_ERR_MAX];
	FILE *f;
	int r;

	if (!s) {
		snprintf(path, sizeof path, "/dev/shm/gw-fuzz-sidecar-%ld.json", (long)getpid());
		atexit(remove_file);
		s = malloc(sizeof *s);
		map = malloc(sizeof *map);
		if (!s || !map)
			abort();
	}
	f = fopen(path, "we");
	if (!f || fwrite(data, 1, size, f) != size || fclose(f) != 0)
		abort();
	err[0] = '\0';
	r = gw_sidecar_read(path, s, err);
	if (r < 0) {
		if (r != -EINVAL || strncmp(err, path, strlen(path)) != 0)
			abort();
		return 0;
	}
	if (s->n_channels < 1 || s->n_channels > GW_MAX_CHANNELS || !(s->rate > 0 && s->rate <= 1e7))
		abort();
	for (size_t i = 0; i < s->n_channels; i++) {
		const struct gw_channel_desc *c = &s->channel[i];

		if (!c->name[0] || strlen(c->name) >= GW_NAME_MAX)
			abort();
		if (c->kind == GW_CHANNEL_ACCEL && !(c->sensitivity_mv_per_g > 0 && isfinite(c->angle_deg)))
			abort();
		if (c->kind == GW_CHANNEL_TACHO && (c->pulses_per_rev < 1 || !isfinite(c->threshold_v)))
			abort();
	}
	memset(map, 0, sizeof *map);
	if (gw_sidecar_apply(s, map, err) == 0) {
		for (size_t i = 0; i < map->n_sensors; i++)
			if (map->sensor[i].channel < 0 || (size_t)map->sensor[i].channel >= s->n_channels)
				abort();
		if (map->has_tacho && (size_t)map->tacho.channel >= s->n_channels)
			abort();
	}
	return 0;
}
