#include "baseline.h"

#include <errno.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "io/gbjson.h"

#define FORMAT "gearwatch-baseline"
/* 5: bins per speed's spread within the block as well (4 put fluctuating and steady blocks
 * of one length together); 4: bins per block length as well as speed (3 put every length in
 * one bin); 3: the planet
 * and sun lines named per line (key "...m1k-2j+1", signature.h version 2), so files of
 * versions 1 and 2, whose planet keys merged three lines, match nothing now */
#define VERSION 5
#define MAD_TO_SD 1.4826

struct dlist {
	double *v;
	size_t n, cap;
};

static int dlist_push(struct dlist *d, double x)
{
	if (d->n == d->cap) {
		size_t cap = d->cap ? 2 * d->cap : 16;
		double *v = realloc(d->v, cap * sizeof *v);

		if (!v)
			return -ENOMEM;
		d->v = v;
		d->cap = cap;
	}
	d->v[d->n++] = x;
	return 0;
}

/* A table of names, each with a list of values per speed bin (index 0 = all speeds). */
struct series {
	char **names;
	struct dlist **vals;   /* vals[name][bin] */
	size_t n, cap;
};

/* A bin of the learner: a speed bin and a block length, in the order first seen. */
struct slot {
	long speed_bin;        /* rpm in [speed_bin bin_rpm, (speed_bin + 1) bin_rpm) */
	double revs;
	bool varying;
	size_t blocks;
};

struct gw_baseline_learner {
	struct gw_gearbox gb;
	double bin_rpm;
	size_t n_bins;         /* series bins: 0 is all, 1 + i is slots[i] */
	struct slot *slots;    /* n_bins - 1 of them */
	size_t *order;         /* slot indices by speed, then length */
	struct series diag, named;
	size_t blocks, skipped;
};

struct bin {
	double rpm_lo, rpm_hi;
	double revs;
	bool varying;
	size_t blocks;
	double *median, *spread;
};

struct gw_baseline {
	struct gw_gearbox gb;
	double bin_rpm;
	size_t n_names;
	char **names;
	struct bin all;
	struct bin *bins;
	size_t n_bins;
	size_t n_named;
	char **named;
	double *named_median;
	size_t blocks, skipped;
	int version;           /* of the file it was read from; VERSION when learned */
};

static int cmp_double(const void *a, const void *b)
{
	const double x = *(const double *)a, y = *(const double *)b;

	return (x > y) - (x < y);
}

void gw_baseline_median_mad(double *xs, size_t n, double *median, double *spread)
{
	double m;

	if (!n) {
		*median = *spread = NAN;
		return;
	}
	qsort(xs, n, sizeof *xs, cmp_double);
	m = n % 2 ? xs[n / 2] : 0.5 * (xs[n / 2 - 1] + xs[n / 2]);
	for (size_t i = 0; i < n; i++)
		xs[i] = fabs(xs[i] - m);
	qsort(xs, n, sizeof *xs, cmp_double);
	*median = m;
	*spread = MAD_TO_SD * (n % 2 ? xs[n / 2] : 0.5 * (xs[n / 2 - 1] + xs[n / 2]));
}

int gw_baseline_learner_new(const struct gw_gearbox *g, double bin_rpm,
			   struct gw_baseline_learner **out)
{
	struct gw_baseline_learner *l;

	if (!(bin_rpm > 0))
		return -EINVAL;
	l = calloc(1, sizeof *l);
	if (!l)
		return -ENOMEM;
	l->gb = *g;
	l->bin_rpm = bin_rpm;
	*out = l;
	return 0;
}

static void series_free(struct series *s, size_t n_bins)
{
	for (size_t i = 0; i < s->n; i++) {
		free(s->names[i]);
		for (size_t b = 0; s->vals[i] && b < n_bins; b++)
			free(s->vals[i][b].v);
		free(s->vals[i]);
	}
	free(s->names);
	free(s->vals);
}

void gw_baseline_learner_free(struct gw_baseline_learner *l)
{
	if (!l)
		return;
	series_free(&l->diag, l->n_bins);
	series_free(&l->named, l->n_bins);
	free(l->slots);
	free(l->order);
	free(l);
}

/* The key of a block length: its carrier revolutions to 1/100 (the lengths the analysis
 * makes are whole fractions of the configured block; a float's last bits must not split a
 * bin). */
static double revs_key(double bins_per_order)
{
	return isfinite(bins_per_order) && bins_per_order > 0 ? round(bins_per_order * 100) / 100
							       : 0;
}

bool gw_baseline_speed_varies(double rpm_min, double rpm_max, double rpm_mean)
{
	return rpm_max - rpm_min > GW_BASELINE_VARYING * rpm_mean;
}

static bool slot_before(const struct slot *a, const struct slot *b)
{
	if (a->speed_bin != b->speed_bin)
		return a->speed_bin < b->speed_bin;
	if (a->revs != b->revs)
		return a->revs < b->revs;
	return !a->varying && b->varying;
}

/* The series bin of (speed_bin, revs, varying), made (every series grown by one bin) when
 * new. */
static int slot_of(struct gw_baseline_learner *l, long speed_bin, double revs, bool varying,
		   size_t *bin)
{
	struct series *ss[2] = { &l->diag, &l->named };
	const size_t n_slots = l->n_bins ? l->n_bins - 1 : 0;
	struct slot *sl;
	size_t *ord, at;

	for (size_t i = 0; i < n_slots; i++)
		if (l->slots[i].speed_bin == speed_bin && l->slots[i].revs == revs &&
		    l->slots[i].varying == varying) {
			*bin = 1 + i;
			return 0;
		}
	for (int k = 0; k < 2; k++)
		for (size_t i = 0; i < ss[k]->n; i++) {
			struct dlist *v = realloc(ss[k]->vals[i], (n_slots + 2) * sizeof *v);

			if (!v)
				return -ENOMEM;
			memset(v + n_slots + 1, 0, sizeof *v);
			ss[k]->vals[i] = v;
		}
	sl = realloc(l->slots, (n_slots + 1) * sizeof *sl);
	if (!sl)
		return -ENOMEM;
	l->slots = sl;
	ord = realloc(l->order, (n_slots + 1) * sizeof *ord);
	if (!ord)
		return -ENOMEM;
	l->order = ord;
	sl[n_slots] = (struct slot){ .speed_bin = speed_bin, .revs = revs, .varying = varying };
	/* insertion keeps the order sorted: there are tens of bins, not thousands */
	for (at = n_slots; at > 0 && slot_before(&sl[n_slots], &sl[ord[at - 1]]); at--)
		ord[at] = ord[at - 1];
	ord[at] = n_slots;
	l->n_bins = n_slots + 2;
	*bin = 1 + n_slots;
	return 0;
}

static int series_push(struct series *s, size_t n_bins, const char *name, size_t bin, double x)
{
	size_t i;

	for (i = 0; i < s->n; i++)
		if (strcmp(s->names[i], name) == 0)
			break;
	if (i == s->n) {
		if (s->n == s->cap) {
			size_t cap = s->cap ? 2 * s->cap : 64;
			char **nn = realloc(s->names, cap * sizeof *nn);

			if (!nn)
				return -ENOMEM;
			s->names = nn;
			/* NOLINTNEXTLINE(bugprone-sizeof-expression): an array of pointers */
			struct dlist **vv = realloc(s->vals, cap * sizeof *vv);

			if (!vv)
				return -ENOMEM;
			s->vals = vv;
			s->cap = cap;
		}
		s->names[i] = strdup(name);
		s->vals[i] = calloc(n_bins, sizeof **s->vals);
		if (!s->names[i] || !s->vals[i]) {
			free(s->names[i]);
			free(s->vals[i]);
			return -ENOMEM;
		}
		s->n++;
	}
	int r = dlist_push(&s->vals[i][0], x);

	return r < 0 ? r : dlist_push(&s->vals[i][bin], x);
}

int gw_baseline_learner_add(struct gw_baseline_learner *l, const struct gw_dvec *v,
			   const struct gw_feature *named, size_t n_named)
{
	const double rpm = v->rpm_mean;
	size_t bin;
	int r;

	/* NaN compares false: a block without a speed or range is skipped too */
	if (!(rpm >= 0 && rpm < 1e7) || !(v->rpm_max - v->rpm_min <= l->bin_rpm)) {
		l->skipped++;
		return GW_BASELINE_SKIPPED;
	}
	if (!l->n_bins)
		l->n_bins = 1;   /* bin 0, all speeds, before any slot */
	r = slot_of(l, (long)floor(rpm / l->bin_rpm), revs_key(v->bins_per_order),
		    gw_baseline_speed_varies(v->rpm_min, v->rpm_max, rpm), &bin);
	if (r < 0)
		return r;
	for (size_t i = 0; i < v->n; i++)
		if (isfinite(v->f[i].db)) {
			r = series_push(&l->diag, l->n_bins, v->f[i].name, bin, v->f[i].db);
			if (r < 0)
				return r;
		}
	for (size_t i = 0; i < n_named; i++)
		if (isfinite(named[i].value)) {
			r = series_push(&l->named, l->n_bins, named[i].name, bin, named[i].value);
			if (r < 0)
				return r;
		}
	l->slots[bin - 1].blocks++;
	l->blocks++;
	return 0;
}

size_t gw_baseline_learner_blocks(const struct gw_baseline_learner *l)
{
	return l->blocks;
}

size_t gw_baseline_learner_skipped(const struct gw_baseline_learner *l)
{
	return l->skipped;
}

static struct gw_baseline_bin_info bin_info(double lo, double hi, double revs, bool varying,
					    size_t blocks)
{
	return (struct gw_baseline_bin_info){ .rpm_lo = lo, .rpm_hi = hi, .carrier_revs = revs,
					      .varying = varying, .blocks = blocks,
					      .learned = blocks >= GW_BASELINE_MIN_BLOCKS };
}

static struct gw_baseline_bin_info slot_info(const struct gw_baseline_learner *l,
					     const struct slot *s)
{
	return bin_info((double)s->speed_bin * l->bin_rpm, (double)(s->speed_bin + 1) * l->bin_rpm,
			s->revs, s->varying, s->blocks);
}

size_t gw_baseline_learner_bins(const struct gw_baseline_learner *l,
				struct gw_baseline_bin_info *out, size_t max)
{
	const size_t n = l->n_bins ? l->n_bins - 1 : 0;

	for (size_t i = 0; i < n && i < max; i++)
		out[i] = slot_info(l, &l->slots[l->order[i]]);
	return n;
}

static int bin_alloc(struct bin *b, size_t n)
{
	b->median = malloc((n ? n : 1) * sizeof *b->median);
	b->spread = malloc((n ? n : 1) * sizeof *b->spread);
	return b->median && b->spread ? 0 : -ENOMEM;
}

static int stats(const struct dlist *d, double *scratch, double *median, double *spread)
{
	/* a feature no block of the bin had has no values (d->v NULL): memcpy wants a pointer */
	if (d->n)
		memcpy(scratch, d->v, d->n * sizeof *scratch);
	gw_baseline_median_mad(scratch, d->n, median, spread);
	return 0;
}

int gw_baseline_learner_finish(const struct gw_baseline_learner *l, struct gw_baseline **out)
{
	struct gw_baseline *h;
	double *scratch = NULL;
	size_t most = 1;
	int r = -ENOMEM;

	if (!l->blocks)
		return -ENODATA;
	h = calloc(1, sizeof *h);
	if (!h)
		return -ENOMEM;
	h->gb = l->gb;
	h->bin_rpm = l->bin_rpm;
	h->blocks = l->blocks;
	h->skipped = l->skipped;
	h->version = VERSION;
	h->n_names = l->diag.n;
	h->names = calloc(h->n_names + 1, sizeof *h->names);
	h->n_named = l->named.n;
	h->named = calloc(h->n_named + 1, sizeof *h->named);
	h->named_median = calloc(h->n_named + 1, sizeof *h->named_median);
	if (!h->names || !h->named || !h->named_median)
		goto cleanup;
	h->n_bins = l->n_bins - 1;
	h->bins = calloc(h->n_bins + 1, sizeof *h->bins);
	if (!h->bins)
		goto cleanup;
	for (size_t i = 0; i < l->diag.n; i++)
		for (size_t b = 0; b < l->n_bins; b++)
			most = l->diag.vals[i][b].n > most ? l->diag.vals[i][b].n : most;
	for (size_t i = 0; i < l->named.n; i++)
		most = l->named.vals[i][0].n > most ? l->named.vals[i][0].n : most;
	scratch = malloc(most * sizeof *scratch);
	if (!scratch || bin_alloc(&h->all, h->n_names) < 0)
		goto cleanup;
	h->all.blocks = l->blocks;
	h->all.rpm_lo = 0;
	h->all.rpm_hi = INFINITY;
	for (size_t i = 0; i < h->n_names; i++) {
		h->names[i] = strdup(l->diag.names[i]);
		if (!h->names[i])
			goto cleanup;
		stats(&l->diag.vals[i][0], scratch, &h->all.median[i], &h->all.spread[i]);
	}
	for (size_t i = 0; i < h->n_named; i++) {
		double spread;

		h->named[i] = strdup(l->named.names[i]);
		if (!h->named[i])
			goto cleanup;
		stats(&l->named.vals[i][0], scratch, &h->named_median[i], &spread);
	}
	for (size_t k = 0; k < h->n_bins; k++) {
		const size_t b = 1 + l->order[k];
		const struct gw_baseline_bin_info bi = slot_info(l, &l->slots[b - 1]);
		struct bin *bn = &h->bins[k];

		bn->rpm_lo = bi.rpm_lo;
		bn->rpm_hi = bi.rpm_hi;
		bn->revs = bi.carrier_revs;
		bn->varying = bi.varying;
		bn->blocks = bi.blocks;
		if (bin_alloc(bn, h->n_names) < 0)
			goto cleanup;
		for (size_t i = 0; i < h->n_names; i++)
			stats(&l->diag.vals[i][b], scratch, &bn->median[i], &bn->spread[i]);
	}
	*out = h;
	h = NULL;
	r = 0;
cleanup:
	free(scratch);
	gw_baseline_free(h);
	return r;
}

void gw_baseline_free(struct gw_baseline *h)
{
	if (!h)
		return;
	for (size_t i = 0; h->names && i < h->n_names; i++)
		free(h->names[i]);
	for (size_t i = 0; h->named && i < h->n_named; i++)
		free(h->named[i]);
	free(h->names);
	free(h->named);
	free(h->named_median);
	free(h->all.median);
	free(h->all.spread);
	for (size_t b = 0; h->bins && b < h->n_bins; b++) {
		free(h->bins[b].median);
		free(h->bins[b].spread);
	}
	free(h->bins);
	free(h);
}

size_t gw_baseline_blocks(const struct gw_baseline *h)
{
	return h->blocks;
}

size_t gw_baseline_skipped(const struct gw_baseline *h)
{
	return h->skipped;
}

int gw_baseline_version(const struct gw_baseline *h)
{
	return h->version;
}

double gw_baseline_bin_rpm(const struct gw_baseline *h)
{
	return h->bin_rpm;
}

size_t gw_baseline_bins(const struct gw_baseline *h, struct gw_baseline_bin_info *out,
			size_t max)
{
	for (size_t b = 0; b < h->n_bins && b < max; b++)
		out[b] = bin_info(h->bins[b].rpm_lo, h->bins[b].rpm_hi, h->bins[b].revs,
				  h->bins[b].varying, h->bins[b].blocks);
	return h->n_bins;
}

/* The learned bins of length revs and kind varying as speed ranges, contiguous bins merged,
 * after buf[used]. */
static size_t learned_ranges(const struct gw_baseline *h, double revs, bool varying, char *buf,
			     size_t used, size_t size)
{
	bool first = true;

	for (size_t b = 0; b < h->n_bins && used < size; b++) {
		const struct bin *bn = &h->bins[b];
		double hi = bn->rpm_hi;

		if (bn->revs != revs || bn->varying != varying || bn->blocks < GW_BASELINE_MIN_BLOCKS)
			continue;
		/* the next bin of this length that is learned and starts where this one ends */
		for (size_t j = b + 1; j < h->n_bins; j++) {
			const struct bin *nx = &h->bins[j];

			if (nx->revs != revs || nx->varying != varying)
				continue;
			if (nx->blocks < GW_BASELINE_MIN_BLOCKS ||
			    fabs(nx->rpm_lo - hi) > 1e-6 * h->bin_rpm)
				break;
			hi = nx->rpm_hi;
			b = j;
		}
		used += (size_t)snprintf(buf + used, size - used, "%s%.0f-%.0f", first ? "" : ", ",
					 bn->rpm_lo, hi);
		first = false;
	}
	return used;
}

void gw_baseline_learned_text(const struct gw_baseline *h, char *buf, size_t size)
{
	size_t used = 0;
	double prev = INFINITY;

	if (!size)
		return;
	buf[0] = 0;
	/* the lengths that have a learned bin, longest first; at each, steady then varying */
	for (;;) {
		double revs = -1;

		for (size_t b = 0; b < h->n_bins; b++)
			if (h->bins[b].blocks >= GW_BASELINE_MIN_BLOCKS && h->bins[b].revs < prev &&
			    h->bins[b].revs > revs)
				revs = h->bins[b].revs;
		if (revs < 0 || used >= size)
			break;
		for (int vary = 0; vary < 2 && used < size; vary++) {
			bool any = false;

			for (size_t b = 0; b < h->n_bins; b++)
				any = any || (h->bins[b].revs == revs && h->bins[b].varying == vary &&
					      h->bins[b].blocks >= GW_BASELINE_MIN_BLOCKS);
			if (!any)
				continue;
			if (used)
				used += (size_t)snprintf(buf + used, size - used, "; ");
			used = learned_ranges(h, revs, vary, buf, used, size);
			if (used < size)
				used += (size_t)(revs > 0 ? snprintf(buf + used, size - used,
								     " rpm at %g revs%s", revs,
								     vary ? " varying" : "")
							  : snprintf(buf + used, size - used, " rpm%s",
								     vary ? " varying" : ""));
		}
		prev = revs;
	}
	if (!used)
		snprintf(buf, size, "no speed");
}

json_t *gw_baseline_bins_json(const struct gw_baseline_bin_info *bins, size_t n)
{
	json_t *a = json_array();

	for (size_t i = 0; a && i < n; i++)
		if (json_array_append_new(a, json_pack("{s:f, s:f, s:f, s:b, s:I, s:b}", "rpm_lo",
						       bins[i].rpm_lo, "rpm_hi", bins[i].rpm_hi,
						       "carrier_revs", bins[i].carrier_revs,
						       "speed_varies", bins[i].varying,
						       "blocks", (json_int_t)bins[i].blocks,
						       "learned", bins[i].learned)) < 0) {
			json_decref(a);
			return NULL;
		}
	return a;
}

void gw_baseline_bins_text(const struct gw_baseline_bin_info *bins, size_t n, char *buf,
			   size_t size)
{
	size_t used = 0;

	if (size)
		buf[0] = 0;
	for (size_t i = 0; i < n && used < size; i++) {
		char len[32] = "";

		if (bins[i].carrier_revs > 0)
			snprintf(len, sizeof len, " %g revs%s", bins[i].carrier_revs,
				 bins[i].varying ? " varying" : "");
		else if (bins[i].varying)
			snprintf(len, sizeof len, " varying");
		used += (size_t)snprintf(buf + used, size - used, "%s%.0f-%.0f rpm%s %zu block%s%s",
					 i ? ", " : "", bins[i].rpm_lo, bins[i].rpm_hi, len,
					 bins[i].blocks, bins[i].blocks == 1 ? "" : "s",
					 bins[i].learned ? "" : " (not learned)");
	}
	if (!n && size)
		snprintf(buf, size, "no bin");
}

static json_t *bin_json(const struct bin *b, size_t n, bool with_range)
{
	json_t *o = json_pack("{s:I, s:o, s:o}", "blocks", (json_int_t)b->blocks, "median",
			      gw_gbjson_numbers_new(b->median, n), "spread", gw_gbjson_numbers_new(b->spread, n));

	if (o && with_range) {
		json_object_set_new(o, "rpm_lo", json_real(b->rpm_lo));
		json_object_set_new(o, "rpm_hi", json_real(b->rpm_hi));
		json_object_set_new(o, "carrier_revs", json_real(b->revs));
		json_object_set_new(o, "speed_varies", json_boolean(b->varying));
	}
	return o;
}

int gw_baseline_save(const struct gw_baseline *h, const char *path, char err[GW_ERR_MAX])
{
	json_t *root = json_object(), *names = json_array(), *bins = json_array(),
	       *feats = json_object();
	int r = -ENOMEM;

	if (!root || !names || !bins || !feats)
		goto cleanup;
	for (size_t i = 0; i < h->n_names; i++)
		json_array_append_new(names, json_string(h->names[i]));
	for (size_t i = 0; i < h->n_named; i++)
		if (isfinite(h->named_median[i]))
			json_object_set_new(feats, h->named[i], json_real(h->named_median[i]));
	for (size_t b = 0; b < h->n_bins; b++)
		json_array_append_new(bins, bin_json(&h->bins[b], h->n_names, true));
	json_object_set_new(root, "format", json_string(FORMAT));
	json_object_set_new(root, "version", json_integer(VERSION));
	json_object_set_new(root, "gearbox", gw_gbjson_new(&h->gb));
	json_object_set_new(root, "bin_rpm", json_real(h->bin_rpm));
	json_object_set_new(root, "blocks", json_integer((json_int_t)h->blocks));
	json_object_set_new(root, "skipped_blocks", json_integer((json_int_t)h->skipped));
	json_object_set(root, "features", feats);
	json_object_set(root, "names", names);
	json_object_set_new(root, "all", bin_json(&h->all, h->n_names, false));
	json_object_set(root, "bins", bins);
	r = gw_gbjson_write(root, path, "baseline", err);
cleanup:
	if (r == -ENOMEM)
		snprintf(err, GW_ERR_MAX, "%.300s: out of memory", path);
	json_decref(root);
	json_decref(names);
	json_decref(bins);
	json_decref(feats);
	return r;
}

static int load_bin(const json_t *o, size_t n, struct bin *b, bool with_range)
{
	json_int_t blocks = 0;

	if (!json_is_object(o) || json_unpack((json_t *)o, "{s:I}", "blocks", &blocks) < 0 ||
	    blocks < 0 || bin_alloc(b, n) < 0)
		return -EINVAL;
	b->blocks = (size_t)blocks;
	if (gw_gbjson_numbers_read(json_object_get(o, "median"), n, b->median) < 0 ||
	    gw_gbjson_numbers_read(json_object_get(o, "spread"), n, b->spread) < 0)
		return -EINVAL;
	b->rpm_lo = 0;
	b->rpm_hi = INFINITY;
	b->revs = 0;
	b->varying = false;
	int vary = 0;

	if (with_range && (json_unpack((json_t *)o, "{s:F, s:F, s:F, s:b}", "rpm_lo", &b->rpm_lo,
				       "rpm_hi", &b->rpm_hi, "carrier_revs", &b->revs,
				       "speed_varies", &vary) < 0 ||
			   !(b->revs >= 0) || b->revs != revs_key(b->revs)))
		return -EINVAL;
	b->varying = vary;
	return 0;
}

int gw_baseline_load(const char *path, const struct gw_gearbox *g, struct gw_baseline **out,
		    char err[GW_ERR_MAX])
{
	json_error_t jerr;
	json_t *root = json_load_file(path, JSON_REJECT_DUPLICATES, &jerr);
	const char *format = NULL;
	json_int_t version = 0, blocks = 0;
	json_t *names, *bins, *feats;
	struct gw_baseline *h = NULL;
	int r = -EINVAL;

	if (!root) {
		snprintf(err, GW_ERR_MAX, "%.300s:%d: baseline: %s", path, jerr.line, jerr.text);
		return -EINVAL;
	}
	if (!json_object_get(root, "format")) {
		snprintf(err, GW_ERR_MAX, "%.300s: a plain feature file, not a learned baseline (no "
			 "\"format\": \"" FORMAT "\"; gearwatch baseline learn makes one)", path);
		r = -ENOMSG;
		goto cleanup;
	}
	if (json_unpack(root, "{s:s, s:I}", "format", &format, "version", &version) < 0 ||
	    strcmp(format, FORMAT) != 0) {
		snprintf(err, GW_ERR_MAX, "%.300s: not a gearwatch baseline (expected \"format\": "
			 "\"" FORMAT "\", made by gearwatch baseline learn)", path);
		goto cleanup;
	}
	if (version != VERSION) {
		snprintf(err, GW_ERR_MAX, "%.200s: baseline version %lld, this gearwatch reads "
			 "version %d%s: learn it again with gearwatch baseline learn (or "
			 "gearwatch ctl learn-baseline)", path, (long long)version, VERSION,
			 version < VERSION ? (version == 4 ? " (version 4 put blocks of one length "
			 "together whether their speed varied or not: a fluctuating speed beside a "
			 "resonance reads lines higher than a steady one)" : version == 3 ?
			 " (version 3 put blocks of every length in one bin: the short blocks of "
			 "sweeps read their lines higher than steady blocks)" : " (older files name "
			 "the planet lines of one sideband together, and the bins of sweeps differ)")
			 : "");
		goto cleanup;
	}
	if (gw_gbjson_check(root, g, path, "baseline", err) < 0)
		goto cleanup;
	h = calloc(1, sizeof *h);
	if (!h) {
		r = -ENOMEM;
		goto cleanup;
	}
	h->gb = *g;
	h->version = (int)version;
	names = json_object_get(root, "names");
	bins = json_object_get(root, "bins");
	feats = json_object_get(root, "features");
	if (json_unpack(root, "{s:F, s:I}", "bin_rpm", &h->bin_rpm, "blocks", &blocks) < 0 ||
	    !(h->bin_rpm > 0) || !json_is_array(names) || !json_is_array(bins) ||
	    !json_is_object(feats)) {
		snprintf(err, GW_ERR_MAX, "%.300s: baseline: expected bin_rpm > 0, blocks, names, "
			 "bins and features", path);
		goto cleanup;
	}
	h->blocks = (size_t)blocks;
	{
		const json_t *sk = json_object_get(root, "skipped_blocks");

		if (sk && (!json_is_integer(sk) || json_integer_value(sk) < 0)) {
			snprintf(err, GW_ERR_MAX, "%.300s: baseline: skipped_blocks must be a whole "
				 "number >= 0", path);
			goto cleanup;
		}
		h->skipped = sk ? (size_t)json_integer_value(sk) : 0;
	}
	h->n_names = json_array_size(names);
	h->names = calloc(h->n_names + 1, sizeof *h->names);
	h->n_bins = json_array_size(bins);
	h->bins = calloc(h->n_bins + 1, sizeof *h->bins);
	h->n_named = json_object_size(feats);
	h->named = calloc(h->n_named + 1, sizeof *h->named);
	h->named_median = calloc(h->n_named + 1, sizeof *h->named_median);
	if (!h->names || !h->bins || !h->named || !h->named_median) {
		r = -ENOMEM;
		goto cleanup;
	}
	for (size_t i = 0; i < h->n_names; i++) {
		const char *s = json_string_value(json_array_get(names, i));

		if (!s || !(h->names[i] = strdup(s))) {
			snprintf(err, GW_ERR_MAX, "%.300s: baseline: names[%zu] is not a string", path, i);
			goto cleanup;
		}
	}
	{
		size_t i = 0;

		/* the iterator functions, not json_object_foreach: cppcheck cannot see macros */
		for (void *it = json_object_iter(feats); it && i < h->n_named;
		     it = json_object_iter_next(feats, it)) {
			const json_t *v = json_object_iter_value(it);

			h->named[i] = strdup(json_object_iter_key(it));
			if (!h->named[i]) {
				r = -ENOMEM;
				goto cleanup;
			}
			h->named_median[i++] = json_is_number(v) ? json_number_value(v) : NAN;
		}
	}
	if (load_bin(json_object_get(root, "all"), h->n_names, &h->all, false) < 0) {
		snprintf(err, GW_ERR_MAX, "%.300s: baseline: \"all\" must hold blocks and a median "
			 "and spread of %zu numbers or nulls", path, h->n_names);
		goto cleanup;
	}
	for (size_t b = 0; b < h->n_bins; b++)
		if (load_bin(json_array_get(bins, b), h->n_names, &h->bins[b], true) < 0) {
			snprintf(err, GW_ERR_MAX, "%.300s: baseline: bins[%zu] must hold rpm_lo, "
				 "rpm_hi, carrier_revs (>= 0, to 1/100), speed_varies (true or false), "
				 "blocks and a median and "
				 "spread of %zu numbers or nulls", path, b, h->n_names);
			goto cleanup;
		}
	for (size_t b = 0; b < h->n_bins; b++) {
		const struct bin *bn = &h->bins[b], *pv = b ? &h->bins[b - 1] : NULL;
		/* after the previous bin: the same speed range at a greater length, or a range
		 * that starts where the previous one ends or later */
		const bool after = !pv || bn->rpm_lo >= pv->rpm_hi ||
				   (bn->rpm_lo == pv->rpm_lo && bn->rpm_hi == pv->rpm_hi &&
				    (bn->revs > pv->revs ||
				     (bn->revs == pv->revs && bn->varying && !pv->varying)));

		if (!(bn->rpm_hi > bn->rpm_lo) || !after) {
			snprintf(err, GW_ERR_MAX, "%.300s: baseline: bins[%zu] (%g-%g rpm, %g revs): "
				 "expected rpm_lo < rpm_hi, bins by rising speed, then length, then "
				 "steady before varying, without overlap", path, b, bn->rpm_lo, bn->rpm_hi, bn->revs);
			goto cleanup;
		}
	}
	*out = h;
	h = NULL;
	r = 0;
cleanup:
	gw_baseline_free(h);
	json_decref(root);
	return r;
}

/* The bin of the same length and kind whose range starts (side > 0) or ends (side < 0) where
 * bins[k]'s ends or starts. */
static const struct bin *neighbour(const struct gw_baseline *h, size_t k, int side, size_t *at)
{
	const double edge = side > 0 ? h->bins[k].rpm_hi : h->bins[k].rpm_lo;

	for (size_t j = 0; j < h->n_bins; j++) {
		const double e = side > 0 ? h->bins[j].rpm_lo : h->bins[j].rpm_hi;

		if (j != k && h->bins[j].revs == h->bins[k].revs &&
		    h->bins[j].varying == h->bins[k].varying && fabs(e - edge) <= 1e-6 * h->bin_rpm) {
			*at = j;
			return &h->bins[j];
		}
	}
	return NULL;
}

/* The bin holding rpm at length revs and kind varying, or h->n_bins. */
static size_t bin_at(const struct gw_baseline *h, double rpm, double revs, bool varying)
{
	size_t k;

	for (k = 0; k < h->n_bins; k++)
		if (rpm >= h->bins[k].rpm_lo && rpm < h->bins[k].rpm_hi && h->bins[k].revs == revs &&
		    h->bins[k].varying == varying)
			break;
	return k;
}

void gw_baseline_ref_at(const struct gw_baseline *h, double rpm, double carrier_revs,
			bool varying, struct gw_baseline_ref *ref)
{
	const double revs = revs_key(carrier_revs);
	size_t k = bin_at(h, rpm, revs, varying), j = 0;
	const struct bin *bn, *nb;
	double c_own, c_nb;

	memset(ref, 0, sizeof *ref);
	/* a steady block whose steady bin is not learned is held to the varying blocks' bin:
	 * their spread is the wider, so it is a fair if blunter reference (a run-up's bins for
	 * a steady speed only the run-up passed); never the other way round */
	if (!varying && (k == h->n_bins || h->bins[k].blocks < GW_BASELINE_MIN_BLOCKS)) {
		const size_t kv = bin_at(h, rpm, revs, true);

		if (kv < h->n_bins && h->bins[kv].blocks >= GW_BASELINE_MIN_BLOCKS)
			k = kv;
	}
	if (k == h->n_bins) {
		const double lo = floor(rpm / h->bin_rpm) * h->bin_rpm;

		ref->bin = bin_info(lo, lo + h->bin_rpm, revs, varying, 0);
		return;
	}
	bn = &h->bins[k];
	ref->bin = bin_info(bn->rpm_lo, bn->rpm_hi, bn->revs, bn->varying, bn->blocks);
	if (!ref->bin.learned)
		return;
	ref->learned = true;
	ref->own = ref->lo = ref->hi = k;
	c_own = 0.5 * (bn->rpm_lo + bn->rpm_hi);
	nb = neighbour(h, k, rpm < c_own ? -1 : 1, &j);
	if (rpm == c_own || !nb || nb->blocks < GW_BASELINE_MIN_BLOCKS)
		return;
	c_nb = 0.5 * (nb->rpm_lo + nb->rpm_hi);
	if (rpm < c_own) {
		ref->lo = j;
		ref->w_hi = (rpm - c_nb) / (c_own - c_nb);
	} else {
		ref->hi = j;
		ref->w_hi = (rpm - c_own) / (c_nb - c_own);
	}
}

int gw_baseline_ref_lookup(const struct gw_baseline *h, const struct gw_baseline_ref *ref,
			   const char *name, double *centre_db, double *spread_db)
{
	size_t i;
	const struct bin *lo, *hi, *own, *other;

	if (!ref->learned)
		return -ERANGE;
	for (i = 0; i < h->n_names; i++)
		if (strcmp(h->names[i], name) == 0)
			break;
	if (i == h->n_names)
		return -ENOENT;
	own = &h->bins[ref->own];
	other = &h->bins[ref->own == ref->lo ? ref->hi : ref->lo];
	if (!isfinite(own->median[i]) || !isfinite(own->spread[i]))
		return -ENOENT;
	/* a neighbour without the feature leaves the speed's own bin alone */
	if (other == own || !isfinite(other->median[i]) || !isfinite(other->spread[i])) {
		*centre_db = own->median[i];
		*spread_db = own->spread[i];
		return 0;
	}
	lo = &h->bins[ref->lo];
	hi = &h->bins[ref->hi];
	*centre_db = lo->median[i] + ref->w_hi * (hi->median[i] - lo->median[i]);
	*spread_db = fmax(lo->spread[i], hi->spread[i]);
	return 0;
}

int gw_baseline_lookup(const struct gw_baseline *h, const char *name, double rpm,
		      double carrier_revs, bool varying, double *centre_db, double *spread_db)
{
	struct gw_baseline_ref ref;

	gw_baseline_ref_at(h, rpm, carrier_revs, varying, &ref);
	return gw_baseline_ref_lookup(h, &ref, name, centre_db, spread_db);
}
