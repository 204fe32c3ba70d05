/* gearwatch plot, one file per kind of picture (spectrum.c, ordermap.c, signal.c, tsa.c,
 * tvms.c, trend.c), each a function of the parsed command line (tools/cmd_plot.c) that
 * computes its numbers, writes them as data files beside a gnuplot script (plot_gp.h) and
 * returns the command's exit status with any message printed. This header holds what they
 * share: the arguments and the common steps of a picture. */
#ifndef GW_PLOT_H
#define GW_PLOT_H

#include <stdbool.h>
#include <stddef.h>
#include <stdio.h>

#include "../plot_gp.h"

#define GW_PLOT_WHO "gearwatch plot"
#define GW_PLOT_G_MS2 9.80665
#define GW_PLOT_MAX_TREND 8

enum { GW_PLOT_FAULT_SUN = 1, GW_PLOT_FAULT_PLANET = 2, GW_PLOT_FAULT_RING = 4 };

struct gw_plot_args {
	const char *kind, *input, *output, *config, *data_dir, *sensor, *title;
	int width, height;
	double order_lo, order_hi;
	bool frequency, linear, stream_time;
	double from_s, duration_s;
	unsigned faults;          /* bit 0 sun, 1 planet, 2 ring */
	bool faults_given;
	double revs, map_revs;
	const char *feature[GW_PLOT_MAX_TREND];
	int n_features;
};

/* --title, else "KIND: INPUT's file name", in buf. */
const char *gw_plot_title(const struct gw_plot_args *a, char *buf, size_t size);

/* Start the picture (--output, --size, --data); 0 or 1 with the message printed. */
int gw_plot_open(const struct gw_plot_args *a, struct gw_gp **g);

/* A data file of the picture, or NULL with the message printed. */
FILE *gw_plot_data(struct gw_gp *g, const char *name);

/* Common end of every kind: run gnuplot, report, clean up (g is freed). 0 or 1. */
int gw_plot_finish(struct gw_gp *g);

int gw_plot_spectrum(const struct gw_plot_args *a);
int gw_plot_ordermap(const struct gw_plot_args *a);
int gw_plot_signal(const struct gw_plot_args *a);
int gw_plot_tsa(const struct gw_plot_args *a);
int gw_plot_tvms(const struct gw_plot_args *a);
int gw_plot_trend(const struct gw_plot_args *a);

#endif
