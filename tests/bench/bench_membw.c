/* Benchmark: this machine's memory bandwidth, the physical limit a replay's throughput is
 * compared with: reading a 256 MiB buffer (a sum of 64-bit words, four accumulators), and
 * copying 128 MiB into another (memcpy), best of 5 each, one thread. Prints figures only.
 * usage: bench_membw [MIB] (default 256) */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static double now_s(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

int main(int argc, char **argv)
{
	const size_t mib = argc > 1 ? (size_t)atoi(argv[1]) : 256;
	const size_t bytes = mib << 20, words = bytes / sizeof(uint64_t);
	uint64_t *a = malloc(bytes), *b = malloc(bytes / 2);
	double best_read = 1e9, best_copy = 1e9;
	uint64_t sink = 0;

	if (!a || !b || mib < 16)
		return 1;
	for (size_t i = 0; i < words; i++)
		a[i] = i;
	memset(b, 1, bytes / 2);
	for (int rep = 0; rep < 5; rep++) {
		double t0 = now_s();
		uint64_t s0 = 0, s1 = 0, s2 = 0, s3 = 0;

		for (size_t i = 0; i + 4 <= words; i += 4) {
			s0 += a[i];
			s1 += a[i + 1];
			s2 += a[i + 2];
			s3 += a[i + 3];
		}
		double t1 = now_s();

		sink += s0 + s1 + s2 + s3;
		memcpy(b, a + (size_t)rep % 2, bytes / 2 - 8);
		double t2 = now_s();

		sink += b[rep];
		if (t1 - t0 < best_read)
			best_read = t1 - t0;
		if (t2 - t1 < best_copy)
			best_copy = t2 - t1;
	}
	const double read_gbs = (double)bytes / best_read / 1e9;
	const double copy_gbs = (double)(bytes / 2) / best_copy / 1e9;
	/* 3 accelerometers + tacho at 51.2 kHz as float volts, at 1000 x real time */
	const double stream_gbs = 4 * 51200.0 * sizeof(float) * 1000 / 1e9;

	printf("bench_membw: one thread, %zu MiB: read %.1f GB/s, memcpy %.1f GB/s (%.1f GB/s "
	       "read + written)\n", mib, read_gbs, copy_gbs, 2 * copy_gbs);
	printf("bench_membw: 4 channels x 51.2 kHz of float samples at 1000x real time are "
	       "%.2f GB/s: reading them once is %.0fx real time at this read bandwidth\n",
	       stream_gbs, 1000 * read_gbs / stream_gbs);
	free(a);
	free(b);
	return sink == 42 ? 2 : 0;
}
