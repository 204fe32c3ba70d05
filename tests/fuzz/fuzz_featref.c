/* libFuzzer target: the feature reference values reader (daemon/featref.h: [baseline] path as named features).
 *
 * The reader takes a path: each input is written to one file in /dev/shm. A refused file
 * must be named in the message; an accepted one must answer lookups with finite numbers only
 * (JSON has no NaN; a reader that let one through would turn every over_baseline alarm off). */
#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "featref.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static char path[64];

static void remove_file(void)
{
	unlink(path);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	static const char *const names[] = { "ring_a.rms", "ring_a.crest", "ring_a.fm4", "", "x" };
	struct gw_featref *b = NULL;
	char err[GW_ERR_MAX];
	FILE *f;

	if (!path[0]) {
		snprintf(path, sizeof path, "/dev/shm/gw-fuzz-baseline-%ld.json", (long)getpid());
		atexit(remove_file);
	}
	f = fopen(path, "we");
	if (!f || fwrite(data, 1, size, f) != size || fclose(f) != 0)
		abort();
	err[0] = '\0';
	if (gw_featref_load(path, &b, err) < 0) {
		if (strncmp(err, path, strlen(path)) != 0)
			abort();
		return 0;
	}
	for (size_t i = 0; i < sizeof names / sizeof names[0]; i++) {
		double v;

		if (gw_featref_get(b, names[i], &v) == 0 && !isfinite(v))
			abort();
	}
	gw_featref_free(b);
	return 0;
}
