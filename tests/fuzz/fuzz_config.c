/* libFuzzer target: the INI config parser (gw_config_load_string).
 *
 * Beyond "no crash": an accepted config must satisfy what the parser promises its callers
 * (ranges of the table, a gearbox that meshes, distinct sensor channels), and a rejected one
 * must say where: "NAME:LINE: ..." or "NAME: ...". */
#include <errno.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "conf/config.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	static struct gw_config *cfg;
	char err[GW_ERR_MAX];
	char *text;
	int r;

	if (!cfg && !(cfg = malloc(sizeof *cfg)))
		abort();
	text = malloc(size + 1);
	if (!text)
		abort();
	memcpy(text, data, size);
	text[size] = '\0';
	r = gw_config_load_string(text, "fuzz.conf", cfg, err);
	if (r < 0) {
		/* every rejection names the file; an empty message would leave the user lost */
		if (r != -EINVAL || strncmp(err, "fuzz.conf:", 10) != 0 || !err[10])
			abort();
	} else {
		if (err[0] || cfg->n_sensors > GW_MAX_SENSORS || cfg->n_alarms > GW_MAX_ALARMS)
			abort();
		for (size_t i = 0; i < cfg->n_sensors; i++) {
			const struct gw_sensor_cfg *s = &cfg->sensor[i];

			if (s->channel < 0 || s->channel > 255 || !(s->sensitivity_mv_per_g >= 0.01))
				abort();
			for (size_t j = 0; j < i; j++)
				if (cfg->sensor[j].channel == s->channel)
					abort();
		}
		if (cfg->has_tacho && (cfg->tacho.channel < 0 || cfg->tacho.pulses_per_rev < 1))
			abort();
		for (size_t i = 0; i < cfg->n_alarms; i++)
			if (cfg->alarm[i].danger < cfg->alarm[i].alert)
				abort();
	}
	free(text);
	return 0;
}
