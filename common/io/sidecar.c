#include "sidecar.h"

#include "base/clock.h"

#include <errno.h>
#include <jansson.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int gw_sidecar_path_for(const char *recording, char *out, size_t size)
{
	const char *slash = strrchr(recording, '/');
	const char *dot = strrchr(recording, '.');
	size_t stem = (dot && (!slash || dot > slash)) ? (size_t)(dot - recording) : strlen(recording);

	if (stem + sizeof ".json" > size || stem > INT_MAX)
		return -ENAMETOOLONG;
	snprintf(out, size, "%.*s.json", (int)stem, recording);
	return 0;
}

int gw_sidecar_write(const char *path, const struct gw_sidecar *s, char err[GW_ERR_MAX])
{
	json_t *root = json_pack("{s:f,s:s,s:s}", "rate", s->rate, "condition", s->condition,
				 "profile", s->profile);
	json_t *channels = json_array();
	int r = 0;

	for (size_t i = 0; i < s->n_channels; i++) {
		const struct gw_channel_desc *c = &s->channel[i];
		json_t *o;

		if (c->kind == GW_CHANNEL_ACCEL)
			o = json_pack("{s:s,s:s,s:f,s:f}", "name", c->name, "kind", "accel",
				      "sensitivity_mv_per_g", c->sensitivity_mv_per_g, "angle_deg",
				      c->angle_deg);
		else if (c->kind == GW_CHANNEL_TACHO)
			o = json_pack("{s:s,s:s,s:i,s:s,s:f}", "name", c->name, "kind", "tacho",
				      "pulses_per_rev", c->pulses_per_rev, "shaft",
				      gw_shaft_name(c->shaft), "threshold_v", c->threshold_v);
		else
			o = json_pack("{s:s,s:s}", "name", c->name, "kind", "other");
		json_array_append_new(channels, o);
	}
	if (s->has_start) {
		char when[32];

		gw_format_wall_time((double)s->start_ms / 1000.0, when);
		json_object_set_new(root, "start_time", json_string(when));
	}
	json_object_set_new(root, "channels", channels);
	if (json_dump_file(root, path, JSON_INDENT(2) | JSON_REAL_PRECISION(12)) < 0) {
		snprintf(err, GW_ERR_MAX, "%s: cannot write: %s", path, strerror(errno));
		r = -EIO;
	}
	json_decref(root);
	return r;
}

static int bad(char err[GW_ERR_MAX], const char *path, const char *what, size_t index)
{
	snprintf(err, GW_ERR_MAX, "%s: channels[%zu]: %s", path, index, what);
	return -EINVAL;
}

int gw_sidecar_read(const char *path, struct gw_sidecar *s, char err[GW_ERR_MAX])
{
	json_error_t jerr;
	json_t *root, *channels;
	int r = 0;

	memset(s, 0, sizeof *s);
	FILE *f = fopen(path, "re");

	if (!f) {
		r = -errno;
		snprintf(err, GW_ERR_MAX, "%s: cannot open: %s", path, strerror(errno));
		return r;
	}
	root = json_loadf(f, JSON_REJECT_DUPLICATES, &jerr);
	fclose(f);
	if (!root) {
		snprintf(err, GW_ERR_MAX, "%s:%d: %s", path, jerr.line, jerr.text);
		return -EINVAL;
	}
	const char *condition = "", *profile = "";
	json_t *rate = json_object_get(root, "rate");

	channels = json_object_get(root, "channels");
	if (!json_is_object(root) || !json_is_number(rate) || !json_is_array(channels)) {
		snprintf(err, GW_ERR_MAX, "%s: expected an object with a number 'rate' and an array "
					  "'channels'", path);
		r = -EINVAL;
		goto out;
	}
	s->rate = json_number_value(rate);
	if (!(s->rate > 0 && s->rate <= 10e6)) {
		snprintf(err, GW_ERR_MAX, "%s: rate %g Hz is out of range (0, 1e7]", path, s->rate);
		r = -EINVAL;
		goto out;
	}
	json_unpack(root, "{s?s,s?s}", "condition", &condition, "profile", &profile);
	json_t *start = json_object_get(root, "start_time");

	if (start && (!json_is_string(start) ||
		      gw_parse_wall_time(json_string_value(start), &s->start_ms) < 0)) {
		char *got = json_dumps(start, JSON_ENCODE_ANY);

		snprintf(err, GW_ERR_MAX, "%s: start_time: expected an ISO 8601 time such as "
			 "\"2026-12-14T08:00:00Z\", got %.64s", path, got ? got : "?");
		free(got);
		r = -EINVAL;
		goto out;
	}
	s->has_start = start != NULL;
	snprintf(s->condition, sizeof s->condition, "%s", condition);
	snprintf(s->profile, sizeof s->profile, "%s", profile);
	if (json_array_size(channels) == 0 || json_array_size(channels) > GW_MAX_CHANNELS) {
		snprintf(err, GW_ERR_MAX, "%s: 'channels' must list 1 to %d channels", path,
			 GW_MAX_CHANNELS);
		r = -EINVAL;
		goto out;
	}
	for (size_t i = 0; i < json_array_size(channels); i++) {
		json_t *c = json_array_get(channels, i);
		struct gw_channel_desc *d = &s->channel[i];
		const char *name = NULL, *kind = NULL, *shaft = "input";
		double sens = 0, angle = 0, threshold = 2.5;
		int ppr = 0;

		if (json_unpack(c, "{s:s,s:s}", "name", &name, "kind", &kind) < 0) {
			r = bad(err, path, "expected an object with strings 'name' and 'kind'", i);
			goto out;
		}
		if (strlen(name) == 0 || strlen(name) >= GW_NAME_MAX) {
			r = bad(err, path, "name must be 1-31 characters", i);
			goto out;
		}
		snprintf(d->name, sizeof d->name, "%s", name);
		if (strcmp(kind, "accel") == 0) {
			if (json_unpack(c, "{s:F,s?F}", "sensitivity_mv_per_g", &sens, "angle_deg",
					&angle) < 0 || !(sens > 0 && isfinite(sens)) || !isfinite(angle)) {
				r = bad(err, path, "an accel needs a positive 'sensitivity_mv_per_g'", i);
				goto out;
			}
			d->kind = GW_CHANNEL_ACCEL;
			d->sensitivity_mv_per_g = sens;
			d->angle_deg = angle;
		} else if (strcmp(kind, "tacho") == 0) {
			if (json_unpack(c, "{s:i,s?s,s?F}", "pulses_per_rev", &ppr, "shaft", &shaft,
					"threshold_v", &threshold) < 0 || ppr < 1 || !isfinite(threshold)) {
				r = bad(err, path, "a tacho needs an integer 'pulses_per_rev' >= 1", i);
				goto out;
			}
			if (strcmp(shaft, "input") != 0 && strcmp(shaft, "carrier") != 0) {
				r = bad(err, path, "shaft must be input or carrier", i);
				goto out;
			}
			d->kind = GW_CHANNEL_TACHO;
			d->pulses_per_rev = ppr;
			d->shaft = strcmp(shaft, "carrier") == 0 ? GW_SHAFT_CARRIER : GW_SHAFT_INPUT;
			d->threshold_v = threshold;
		} else if (strcmp(kind, "other") == 0) {
			d->kind = GW_CHANNEL_OTHER;
		} else {
			r = bad(err, path, "kind must be accel, tacho or other", i);
			goto out;
		}
		s->n_channels++;
	}
out:
	json_decref(root);
	return r;
}

int gw_sidecar_apply(const struct gw_sidecar *s, struct gw_chanmap *map, char err[GW_ERR_MAX])
{
	size_t n_sensors = 0;
	bool tacho = false;

	for (size_t i = 0; i < s->n_channels; i++) {
		const struct gw_channel_desc *d = &s->channel[i];

		if (d->kind == GW_CHANNEL_ACCEL) {
			if (n_sensors >= GW_MAX_SENSORS) {
				snprintf(err, GW_ERR_MAX, "sidecar: more than %d accelerometers",
					 GW_MAX_SENSORS);
				return -EINVAL;
			}
			struct gw_sensor_cfg *sc = &map->sensor[n_sensors++];

			memset(sc, 0, sizeof *sc);
			snprintf(sc->name, sizeof sc->name, "%s", d->name);
			sc->channel = (int)i;
			sc->sensitivity_mv_per_g = d->sensitivity_mv_per_g;
			sc->angle_deg = d->angle_deg;
		} else if (d->kind == GW_CHANNEL_TACHO && !tacho) {
			tacho = true;
			map->tacho.channel = (int)i;
			map->tacho.pulses_per_rev = d->pulses_per_rev;
			map->tacho.shaft = d->shaft;
			map->tacho.threshold_v = d->threshold_v;
		}
	}
	map->n_sensors = n_sensors;
	map->has_tacho = tacho;
	return 0;
}

void gw_sidecar_from_rig(const struct gw_rig *rig, double rate, struct gw_sidecar *s)
{
	int max_channel = rig->tacho ? rig->tacho->channel : -1;

	memset(s, 0, sizeof *s);
	s->rate = rate;
	for (size_t i = 0; i < rig->n_sensors; i++)
		if (rig->sensor[i].channel > max_channel)
			max_channel = rig->sensor[i].channel;
	for (int ch = 0; ch <= max_channel && ch < GW_MAX_CHANNELS; ch++) {
		struct gw_channel_desc *d = &s->channel[ch];
		const struct gw_sensor_cfg *sc = gw_rig_sensor_by_channel(rig, ch);

		if (sc) {
			snprintf(d->name, sizeof d->name, "%s", sc->name);
			d->kind = GW_CHANNEL_ACCEL;
			d->sensitivity_mv_per_g = sc->sensitivity_mv_per_g;
			d->angle_deg = sc->angle_deg;
		} else if (rig->tacho && rig->tacho->channel == ch) {
			snprintf(d->name, sizeof d->name, "tacho");
			d->kind = GW_CHANNEL_TACHO;
			d->pulses_per_rev = rig->tacho->pulses_per_rev;
			d->shaft = rig->tacho->shaft;
			d->threshold_v = rig->tacho->threshold_v;
		} else {
			snprintf(d->name, sizeof d->name, "unused%d", ch);
			d->kind = GW_CHANNEL_OTHER;
		}
		s->n_channels = (size_t)ch + 1;
	}
}
