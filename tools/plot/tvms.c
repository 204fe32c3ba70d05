/* gearwatch plot tvms: each mesh's stiffness over time, defect drops marked. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "plot.h"

#define TVMS_MAX_COLS 32

/* The CSV of `gearwatch simulate --tvms`: a header row of column names, the first the time,
 * the others one mesh stiffness each (N/m); the test stage's columns ("test_...") are drawn
 * when there are any, since the defects are there. The two values a column takes most often
 * are the healthy single- and double-contact levels (model/tvms.h); the planar model passes
 * between them on smooth ramps, so only a value below the lower level is a defect drop: a
 * defect lowers a pair's stiffness, and where it is the only pair in contact the mesh falls
 * below its single-contact level. Only [--from, --from + --duration] is read. */
static int cmp_double(const void *a, const void *b)
{
	const double x = *(const double *)a, y = *(const double *)b;

	return (x > y) - (x < y);
}

int gw_plot_tvms(struct gw_plot *p)
{
	const struct gw_plot_args *a = p->a;
	FILE *in = p->in, *f, *sc;
	char line[4096], *names[TVMS_MAX_COLS] = { 0 }, q[600];
	int ncol = 0, use[TVMS_MAX_COLS] = { 0 }, st = GW_EXIT_FAILURE, n_use = 0, n_test = 0;
	double *v = NULL, *sorted = NULL;
	size_t rows = 0, cap = 0;
	long lineno = 1;

	if (!fgets(line, sizeof line, in)) {
		fprintf(stderr, GW_PLOT_WHO ": %s:1: empty; expected a header row of column names\n",
			a->input);
		goto out;
	}
	line[strcspn(line, "\r\n")] = '\0';
	for (char *save = NULL, *t = strtok_r(line, ",", &save); t; t = strtok_r(NULL, ",", &save)) {
		if (ncol == TVMS_MAX_COLS) {
			fprintf(stderr, GW_PLOT_WHO ": %s:1: more than %d columns\n", a->input,
				TVMS_MAX_COLS);
			goto out;
		}
		names[ncol] = strdup(t);
		if (!names[ncol])
			goto out;
		if (ncol > 0 && strncmp(t, "test_", 5) == 0)
			n_test++;
		ncol++;
	}
	for (int c = 1; c < ncol; c++)
		if (!n_test || strncmp(names[c], "test_", 5) == 0) {
			use[c] = 1;
			n_use++;
		}
	if (ncol < 2) {
		fprintf(stderr, GW_PLOT_WHO ": %s:1: expected a header 'time_s,MESH1,MESH2,...'\n",
			a->input);
		goto out;
	}
	while (fgets(line, sizeof line, in)) {
		char *at = line, *end;
		double t;

		lineno++;
		t = strtod(at, &end);
		if (end == at) {
			fprintf(stderr, GW_PLOT_WHO ": %s:%ld: expected %d comma-separated numbers\n",
				a->input, lineno, ncol);
			goto out;
		}
		if (t < a->from_s)
			continue;
		if (t > a->from_s + a->duration_s)
			break;
		if (rows == cap) {
			double *nv;

			cap = cap ? 2 * cap : 4096;
			nv = realloc(v, sizeof *v * cap * (size_t)ncol);
			if (!nv)
				goto out;
			v = nv;
		}
		for (int c = 0; c < ncol; c++) {
			v[rows * (size_t)ncol + (size_t)c] = strtod(at, &end);
			if (end == at || (c + 1 < ncol && *end != ',')) {
				fprintf(stderr, GW_PLOT_WHO ": %s:%ld: expected %d comma-separated "
					"numbers\n", a->input, lineno, ncol);
				goto out;
			}
			at = end + 1;
		}
		rows++;
	}
	if (rows < 2) {
		fprintf(stderr, GW_PLOT_WHO ": %s: %zu rows within %g..%g s; expected a stiffness "
			"series\n", a->input, rows, a->from_s, a->from_s + a->duration_s);
		goto out;
	}
	sorted = malloc(sizeof *sorted * rows);
	if (!sorted || gw_plot_begin(p))
		goto out;
	f = gw_plot_data(p, "tvms.dat");
	if (!f)
		goto out;
	double lvl[TVMS_MAX_COLS][2] = { { 0 } };
	size_t drops[TVMS_MAX_COLS] = { 0 };

	for (int c = 1; c < ncol; c++) {
		size_t best_n[2] = { 0, 0 };

		if (!use[c])
			continue;
		for (size_t r = 0; r < rows; r++)
			sorted[r] = v[r * (size_t)ncol + (size_t)c];
		qsort(sorted, rows, sizeof *sorted, cmp_double);
		for (size_t i = 0; i < rows;) {
			size_t j = i;

			while (j < rows && fabs(sorted[j] - sorted[i]) <= 1e-6 * fabs(sorted[i]))
				j++;
			if (j - i > best_n[0]) {
				best_n[1] = best_n[0];
				lvl[c][1] = lvl[c][0];
				best_n[0] = j - i;
				lvl[c][0] = sorted[i];
			} else if (j - i > best_n[1]) {
				best_n[1] = j - i;
				lvl[c][1] = sorted[i];
			}
			i = j;
		}
		if (!best_n[1])
			lvl[c][1] = lvl[c][0];
	}
	fprintf(f, "# %s: %s, then per mesh: stiffness N/m, 1 where it is a defect drop (else NaN)\n#",
		a->input, names[0]);
	for (int c = 1; c < ncol; c++)
		if (use[c])
			fprintf(f, " %s drop", names[c]);
	fputc('\n', f);
	for (size_t r = 0; r < rows; r++) {
		fprintf(f, "%.7g", v[r * (size_t)ncol]);
		for (int c = 1; c < ncol; c++) {
			const double k = v[r * (size_t)ncol + (size_t)c];
			const double lo = fmin(lvl[c][0], lvl[c][1]);
			const bool drop = k < lo - 1e-6 * fabs(lo);

			if (!use[c])
				continue;
			drops[c] += drop;
			fprintf(f, " %.7g %s", k, drop ? "1" : "NaN");
		}
		fputc('\n', f);
	}
	fclose(f);
	sc = p->sc;
	fprintf(sc, "set multiplot layout %d,1 title %s font ',10'\nset lmargin 12\nunset key\n",
		n_use, p->title);
	fprintf(sc, "set style textbox opaque noborder\n");
	fprintf(sc, "set format x ''\nset format y '%%.1e'\nset ytics font ',7'\n"
		    "set tmargin 0.6\nset bmargin 0.6\nset offsets 0, 0, graph 0.1, graph 0.1\n");
	for (int c = 1, k = 0, col = 2; c < ncol; c++) {
		if (!use[c])
			continue;
		k++;
		if (k == n_use)
			fprintf(sc, "set format x '%%g'\nset xlabel %s\nset bmargin 3\n",
				gw_gp_quote(names[0], q, sizeof q));
		char shortname[64];
		const char *nm = names[c] + (strncmp(names[c], "test_", 5) == 0 ? 5 : 0);
		size_t nl = strlen(nm);

		/* "test_sun_p1_n_per_m" -> "sun p1 (N/m)" */
		if (nl > 8 && strcmp(nm + nl - 8, "_n_per_m") == 0)
			nl -= 8;
		snprintf(shortname, sizeof shortname, "%.*s (N/m)", (int)(nl < 40 ? nl : 40), nm);
		for (char *u = shortname; *u; u++)
			if (*u == '_')
				*u = ' ';
		fprintf(sc, "set ylabel %s font ',8'\n", gw_gp_quote(shortname, q, sizeof q));
		fprintf(sc, "set label 1 '%zu samples off the healthy levels %.3g / %.3g N/m' at graph "
			    "0.99, graph 0.88 right front boxed font ',7' tc rgb '%s'\n", drops[c],
			lvl[c][1] < lvl[c][0] ? lvl[c][1] : lvl[c][0],
			lvl[c][1] < lvl[c][0] ? lvl[c][0] : lvl[c][1],
			drops[c] ? "#d62728" : "#555555");
		fprintf(sc, "plot %s using 1:%d with steps lc rgb '#444444', '' using 1:($%d*$%d) "
			    "with points pt 7 ps 0.3 lc rgb '#d62728'\n",
			gw_gp_file(p->g, "tvms.dat"), col, col, col + 1);
		col += 2;
	}
	fprintf(sc, "unset multiplot\n");
	st = gw_plot_finish(p);
out:
	for (int c = 0; c < ncol; c++)
		free(names[c]);
	free(v);
	free(sorted);
	return st;
}
