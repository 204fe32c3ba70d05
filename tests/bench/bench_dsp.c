/* Benchmark: tacho + order tracking + order spectrum + features (the whole gw_analysis
 * pipeline) on 4 accelerometers of 51.2 kHz and a tacho, against numpy/scipy
 * (tests/bench/bench_dsp.py under /usr/bin/python3): the minimal order-tracking pipeline and
 * the same work as gearwatch, each timed in CPU seconds of its computation alone. Prints
 * figures only.
 * usage: bench_dsp [SECONDS] (default 60) */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "../unit/signals.h"
#include "conf/config.h"
#include "dsp/analysis.h"

#define FS 51200
#define N_ACC 4
#define CH (N_ACC + 1)

static int blocks;

static void on_result(const struct gw_analysis_result *r, void *user)
{
	(void)r;
	(void)user;
	blocks++;
}

static double cpu_s(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
	return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

int main(int argc, char **argv)
{
	const double dur = argc > 1 ? atof(argv[1]) : 60;
	struct sig s = { .fs = FS, .rpm0 = 600, .rpm1 = 1200, .dur_s = dur, .ppr = 1,
			 .n_lines = 3, .noise_ms2 = 0.3,
			 .line = { { .carrier_order = 65, .amp_ms2 = 2, .am_order = 3, .am_depth = 0.2 },
				   { .carrier_order = 130, .amp_ms2 = 0.7 },
				   { .carrier_order = 12.1875, .amp_ms2 = 0.2 } } };
	size_t n;
	float *x1 = sig_render(&s, &n), *x = malloc(n * CH * sizeof(float));
	struct gw_config cfg;
	struct gw_analysis_opts o;
	struct gw_analysis *a;

	if (!x1 || !x)
		return 1;
	for (size_t i = 0; i < n; i++) {
		for (int c = 0; c < N_ACC; c++)
			x[i * CH + c] = x1[2 * i] * (1.0f + 0.1f * c);
		x[i * CH + N_ACC] = x1[2 * i + 1];
	}
	free(x1);
	sig_config(&cfg, 1);
	cfg.n_sensors = N_ACC;
	for (int c = 0; c < N_ACC; c++) {
		snprintf(cfg.sensor[c].name, sizeof cfg.sensor[c].name, "acc%d", c);
		cfg.sensor[c].channel = c;
		cfg.sensor[c].sensitivity_mv_per_g = 100;
	}
	cfg.tacho.channel = N_ACC;
	gw_analysis_opts_default(&o, NULL);
	o.on_result = on_result;
	struct gw_rig rig = gw_config_rig(&cfg);
	if (gw_analysis_new(&rig, FS, &o, &a) < 0)
		return 1;
	double t0 = cpu_s();

	for (size_t i = 0; i < n; i += 4096)
		gw_analysis_push(a, x + i * CH, i + 4096 < n ? 4096 : n - i, CH);
	double c_cpu = cpu_s() - t0;

	gw_analysis_free(a);
	free(x);
	const double samples = (double)n * N_ACC;

	printf("bench_dsp: gearwatch C, %d x %d Hz, %.0f s run-up 600->1200 rpm, %d blocks: "
	       "CPU %.3f s, %.3g samples/CPU s, %.0fx real time (4 channels, one core)\n",
	       N_ACC, FS, dur, blocks, c_cpu, samples / c_cpu, dur / c_cpu);

	char cmd[256];
	FILE *p;
	double py_min = 0, py_full = 0;

	snprintf(cmd, sizeof cmd, "/usr/bin/python3 tests/bench/bench_dsp.py %g", dur);
	p = popen(cmd, "r");
	if (p) {
		char line[512];

		while (fgets(line, sizeof line, p)) {
			if (strncmp(line, "cpu_s_minimal ", 14) == 0)
				py_min = atof(line + 14);
			else if (strncmp(line, "cpu_s_full ", 11) == 0)
				py_full = atof(line + 11);
			else
				fputs(line, stdout);
		}
		pclose(p);
	}
	if (py_min > 0 && py_full > 0) {
		printf("bench_dsp: numpy/scipy minimal order tracking (anti-alias, spline, Hann FFT): "
		       "CPU %.3f s, %.0fx real time; gearwatch's whole analysis is %.1fx faster\n",
		       py_min, dur / py_min, py_min / c_cpu);
		printf("bench_dsp: numpy/scipy the same work as gearwatch (but the families and "
		       "top lines): CPU %.3f s, %.0fx real time; gearwatch is %.1fx faster\n",
		       py_full, dur / py_full, py_full / c_cpu);
	} else {
		printf("bench_dsp: numpy/scipy comparison unavailable (/usr/bin/python3 with numpy "
		       "and scipy needed)\n");
	}
	return 0;
}
