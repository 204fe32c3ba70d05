/* libFuzzer target: whole candump -l logs through the daemon's candump source (line reader,
 * parser, CAN decoder, block hand-over), as fast as possible.
 *
 * The source opens a path: each input is written to one file in /dev/shm. Checks: blocks fit
 * their capacity, never go back in stream time, start where the last one ended unless
 * flagged as a gap, hold finite samples only; the replay ends with -ENODATA, or -EBADMSG
 * with "PATH:LINE:COLUMN: expected ..." for a malformed line. */
#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "source.h"

#define BLOCK_FRAMES 64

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
	static float buf[BLOCK_FRAMES * 3];
	char err[GW_ERR_MAX];
	bool have_prev = false;
	uint64_t prev_end = 0;
	FILE *f;
	int r;

	if (!s) {
		snprintf(path, sizeof path, "/dev/shm/gw-fuzz-candump-%ld.log", (long)getpid());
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
	cfg->source.type = GW_SOURCE_CANDUMP;
	snprintf(cfg->source.path, sizeof cfg->source.path, "%s", path);
	cfg->source.realtime = false;
	cfg->source.channels = 3;
	cfg->source.block_frames = BLOCK_FRAMES;
	cfg->has_tacho = true;
	cfg->tacho.channel = 2;
	gw_source_init(s, cfg);
	if (s->ops->open(s, err) < 0)
		abort(); /* the file exists and the mapping is valid */
	for (;;) {
		struct gw_block blk = { .capacity = BLOCK_FRAMES, .channels = 3, .data = buf };

		r = s->ops->read(s, &blk);
		if (blk.n_frames > blk.capacity)
			abort();
		if (blk.n_frames) {
			if (have_prev && (blk.first_frame < prev_end ||
					  (!blk.gap_before && blk.first_frame != prev_end)))
				abort();
			for (size_t i = 0; i < (size_t)blk.n_frames * 3; i++)
				if (!isfinite(buf[i]))
					abort();
			have_prev = true;
			prev_end = blk.first_frame + blk.n_frames;
		}
		if (r == 1)
			continue;
		if (r == -ENODATA)
			break;
		if (r == -EBADMSG) {
			if (strncmp(s->err, path, strlen(path)) != 0 || !strstr(s->err, ": expected "))
				abort();
			break;
		}
		abort(); /* 0 (nothing to wait on) or another error: would spin or is unexplained */
	}
	s->ops->close(s);
	return 0;
}
