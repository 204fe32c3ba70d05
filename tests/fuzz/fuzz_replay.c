/* libFuzzer target: audio files through the daemon's replay source (libsndfile).
 *
 * The replay driver opens paths, so each input is written to one file in /dev/shm and
 * replayed with the config's channel map, as fast as possible. Checks: open either succeeds
 * with 1..GW_MAX_STREAM_CHANNELS channels and a positive rate or fails with a message naming
 * the file; every delivered sample is finite (NaN/Inf are replaced and counted); frame
 * indices are contiguous; reading ends with -ENODATA or a named error, never a hang
 * (bounded by MAX_FRAMES: an absurd header cannot make a tiny file last forever). */
#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "source.h"

#define BLOCK_FRAMES 512
#define MAX_FRAMES (1u << 22)

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static char path[64];

static void remove_file(void)
{
	unlink(path);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	static struct gw_source *s;
	static struct gw_config *cfg;
	static float buf[BLOCK_FRAMES * GW_MAX_STREAM_CHANNELS];
	char err[GW_ERR_MAX];
	uint64_t next = 0;
	FILE *f;
	int r;

	if (!s) {
		snprintf(path, sizeof path, "/dev/shm/gw-fuzz-replay-%ld.wav", (long)getpid());
		atexit(remove_file);
		s = malloc(sizeof *s);
		cfg = malloc(sizeof *cfg);
		if (!s || !cfg)
			abort();
	}
	f = fopen(path, "we");
	if (!f || fwrite(data, 1, size, f) != size || fclose(f) != 0)
		abort();
	gw_config_defaults(cfg);
	snprintf(cfg->source.path, sizeof cfg->source.path, "%s", path);
	cfg->source.realtime = false;
	cfg->source.channel_map = GW_MAP_CONFIG;
	gw_source_init(s, cfg);
	err[0] = '\0';
	r = s->ops->open(s, err);
	if (r < 0) {
		if (strncmp(err, path, strlen(path)) != 0)
			abort();
		return 0;
	}
	if (s->channels < 1 || s->channels > GW_MAX_STREAM_CHANNELS || !(s->rate > 0))
		abort();
	while (next < MAX_FRAMES) {
		struct gw_block blk = { .capacity = BLOCK_FRAMES, .channels = (uint32_t)s->channels,
					.data = buf };

		r = s->ops->read(s, &blk);
		if (blk.n_frames > blk.capacity || (blk.n_frames && blk.first_frame != next))
			abort();
		for (size_t i = 0; i < (size_t)blk.n_frames * (size_t)s->channels; i++)
			if (!isfinite(buf[i]))
				abort();
		next += blk.n_frames;
		if (r == 1)
			continue;
		if (r == 0 && blk.n_frames == 0)
			abort(); /* no fds to wait on and nothing read: would spin */
		if (r < 0 && r != -ENODATA && !s->err[0])
			abort();
		if (r < 0)
			break;
	}
	s->ops->close(s);
	return 0;
}
