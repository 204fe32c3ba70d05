#include "clock.h"

#include <math.h>
#include <stdio.h>
#include <time.h>

uint64_t gw_now_ns(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (uint64_t)ts.tv_sec * 1000000000u + (uint64_t)ts.tv_nsec;
}

double gw_wall_now(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_REALTIME, &ts);
	return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

void gw_format_wall_time(double unix_s, char out[32])
{
	time_t sec = (time_t)floor(unix_s);
	int ms = (int)((unix_s - (double)sec) * 1000);
	struct tm tm;

	if (ms > 999)
		ms = 999;
	if (ms < 0)
		ms = 0;
	gmtime_r(&sec, &tm);
	size_t n = strftime(out, 32, "%Y-%m-%dT%H:%M:%S", &tm);

	snprintf(out + n, 32 - n, ".%03uZ", (unsigned)ms % 1000u);
}
