/* Pictures through gnuplot: data files and a script in a directory, then `gnuplot SCRIPT`.
 *
 * Everything a picture shows is computed in C and written as whitespace-separated columns
 * (one file per series, '#' header naming the columns); gnuplot (pngcairo terminal) only
 * draws. The directory is a fresh temporary one removed by gw_gp_end, or the caller's
 * (--data DIR), kept, so that tests and users can read the numbers behind a picture and
 * rerun `gnuplot plot.gp`.
 *
 * Script lines are written through gw_gp_script(); gw_gp_quote() gives a path or label as a
 * gnuplot single-quoted string (a quote is doubled). */
#ifndef GW_PLOT_GP_H
#define GW_PLOT_GP_H

#include <stdio.h>

#include "conf/config.h"

struct gw_gp;

/* png: the output; width x height pixels; data_dir: NULL for a temporary directory.
 * The script starts with the terminal and output lines. 0 or negative errno, err set. */
int gw_gp_begin(const char *png, int width, int height, const char *data_dir,
		struct gw_gp **out, char err[GW_ERR_MAX]);

/* Create DIR/name for writing; NULL with err set. The caller fcloses it before gw_gp_run. */
FILE *gw_gp_data(struct gw_gp *g, const char *name, char err[GW_ERR_MAX]);

/* The full path of DIR/name, quoted for gnuplot, in a buffer valid until the next call. */
const char *gw_gp_file(struct gw_gp *g, const char *name);

/* The script being written. */
FILE *gw_gp_script(struct gw_gp *g);

/* s as a gnuplot single-quoted string, in buf. */
const char *gw_gp_quote(const char *s, char *buf, size_t size);

/* Close the script and run gnuplot on it; on failure err holds gnuplot's first error line.
 * 0 or negative errno. */
int gw_gp_run(struct gw_gp *g, char err[GW_ERR_MAX]);

/* Remove a temporary directory (not the caller's) and free. */
void gw_gp_end(struct gw_gp *g);

/* Width and height from "WxH" (16..10000 each); 0 or -EINVAL. */
int gw_gp_parse_size(const char *s, int *width, int *height);

#endif
