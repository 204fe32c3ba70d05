/* gearwatch plot, one file per kind of picture (spectrum.c, ordermap.c, signal.c, tsa.c,
 * tvms.c, trend.c, rms.c). The command (tools/cmd_plot.c) parses the options and opens the input;
 * the kind computes its numbers, writes them as data files beside a gnuplot script
 * (plot_gp.h) and returns the command's exit status with any message printed. This header
 * holds what they share: the arguments and the common steps of a picture. */
#ifndef GW_PLOT_H
#define GW_PLOT_H

#include <stdbool.h>
#include <stddef.h>
#include <stdio.h>

#include "../cli.h"
#include "../filerun.h"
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

/* One picture in the making: its input, opened by the command for the kind (a recording,
 * or a text file for tvms and trend), and once gw_plot_begin has run, gnuplot's directory and
 * script with the title ready to use. gw_plot_close frees whatever is open. */
struct gw_plot {
	const struct gw_plot_args *a;
	struct gw_filerun rec;     /* recording kinds */
	bool has_rec;
	int sensor;                /* index into rec.cfg.sensor of --sensor (default the first) */
	FILE *in;                  /* text kinds */
	struct gw_gp *g;           /* from gw_plot_begin to gw_plot_finish */
	FILE *sc;                  /* g's script */
	char title[600];           /* --title, else "KIND: INPUT's file name", quoted for gnuplot */
};

/* Open a->input as a recording with a->config and find a->sensor in it; or as a text file.
 * 0, or an exit status with the message printed; p is ready for gw_plot_close either way. */
int gw_plot_open_recording(struct gw_plot *p, const struct gw_plot_args *a);
int gw_plot_open_text(struct gw_plot *p, const struct gw_plot_args *a);

/* Start the picture (--output, --size, --data): p->g, p->sc, p->title. 0 or 1 with the
 * message printed. */
int gw_plot_begin(struct gw_plot *p);

/* A data file of the picture, or NULL with the message printed. */
FILE *gw_plot_data(struct gw_plot *p, const char *name);

/* Run gnuplot on the script and end the picture. 0 or 1 with the message printed. */
int gw_plot_finish(struct gw_plot *p);

void gw_plot_close(struct gw_plot *p);

struct gw_tacho_opts;
/* A tacho tracker's options for the recording's tacho channel (its rate and the configured
 * threshold, hysteresis and pulses per revolution); the ratio is left at its default. */
void gw_plot_tacho_opts(const struct gw_filerun *rec, struct gw_tacho_opts *to);

/* The kinds: the picture of p's input. 0 or an exit status with the message printed. */
int gw_plot_spectrum(struct gw_plot *p);
int gw_plot_ordermap(struct gw_plot *p);
int gw_plot_signal(struct gw_plot *p);
int gw_plot_tsa(struct gw_plot *p);
int gw_plot_tvms(struct gw_plot *p);
int gw_plot_trend(struct gw_plot *p);
int gw_plot_rms(struct gw_plot *p);

#endif
