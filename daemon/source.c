#define _GNU_SOURCE /* ppoll */
#include "source.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

bool gw_source_wait_until(const struct gw_source *s, uint64_t deadline_ns)
{
	for (;;) {
		uint64_t now = gw_now_ns();
		struct pollfd p = { .fd = s->stop_fd, .events = POLLIN };
		struct timespec ts;
		int r;

		if (now >= deadline_ns)
			return false;
		ts.tv_sec = (time_t)((deadline_ns - now) / 1000000000u);
		ts.tv_nsec = (long)((deadline_ns - now) % 1000000000u);
		r = ppoll(&p, s->stop_fd >= 0 ? 1 : 0, &ts, NULL);
		if (r > 0)
			return true;
		if (r < 0 && errno != EINTR)
			return false;
	}
}

const struct gw_source_ops *gw_source_ops_for(enum gw_source_type type)
{
	switch (type) {
	case GW_SOURCE_REPLAY:
		return &gw_source_replay_ops;
	case GW_SOURCE_ALSA:
		return &gw_source_alsa_ops;
	case GW_SOURCE_CAN:
		return &gw_source_can_ops;
	case GW_SOURCE_CANDUMP:
		return &gw_source_candump_ops;
	}
	return &gw_source_replay_ops;
}

/* The CAN decoder's mapping (the can and candump drivers'). */
static void can_map(const struct gw_config *cfg, struct gw_can_map *map)
{
	map->can = cfg->can;
	map->channels = cfg->source.channels;
	map->tacho_channel = cfg->has_tacho ? cfg->tacho.channel : -1;
	map->pulses_per_rev = cfg->has_tacho ? cfg->tacho.pulses_per_rev : 1;
	map->threshold_v = cfg->tacho.threshold_v;
	map->block_frames = cfg->source.block_frames;
}

/* The first of the replay's files: [source] path lists them separated by blanks. */
static void first_file(const struct gw_source *s, char *out, size_t size)
{
	const char *p = s->cfg.path + strspn(s->cfg.path, " \t");
	const size_t n = strcspn(p, " \t");

	snprintf(out, size, "%.*s", (int)n, p);
}

void gw_source_describe(const struct gw_source *s, char *out, size_t size)
{
	char file[4096];

	switch (s->cfg.type) {
	case GW_SOURCE_REPLAY:
		first_file(s, file, sizeof file);
		snprintf(out, size, "recording %s", file);
		return;
	case GW_SOURCE_ALSA:
		snprintf(out, size, "ALSA device '%s'", s->cfg.device);
		return;
	case GW_SOURCE_CAN:
		snprintf(out, size, "CAN interface '%s'", s->cfg.interface);
		return;
	case GW_SOURCE_CANDUMP:
		snprintf(out, size, "candump log %s", s->cfg.path);
		return;
	}
	snprintf(out, size, "the input");
}

void gw_source_init(struct gw_source *s, const struct gw_config *cfg)
{
	memset(s, 0, sizeof *s);
	s->ops = gw_source_ops_for(cfg->source.type);
	s->cfg = cfg->source;
	can_map(cfg, &s->can);
	snprintf(s->conf_path, sizeof s->conf_path, "%s", cfg->path);
	gw_config_get_map(cfg, &s->map);
	s->stop_fd = -1;
}
