#include "signature.h"

#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "io/gbjson.h"

#define FORMAT "gearwatch-signatures"
#define VERSION GW_SIG_VERSION

static const char *const cond_names[GW_SIG_COND_COUNT] = { "healthy", "spall", "crack",
							   "combined" };

const char *gw_sig_cond_name(enum gw_sig_cond c)
{
	return (unsigned)c < GW_SIG_COND_COUNT ? cond_names[c] : "?";
}

int gw_sig_new(const struct gw_gearbox *g, struct gw_signatures **out)
{
	struct gw_signatures *s = calloc(1, sizeof *s);

	if (!s)
		return -ENOMEM;
	s->gb = *g;
	s->block_revs = gw_sig_resolution_revs(g);
	*out = s;
	return 0;
}

void gw_sig_free(struct gw_signatures *s)
{
	if (!s)
		return;
	for (size_t i = 0; i < s->n_keys; i++)
		free(s->keys[i]);
	for (size_t r = 0; r < s->n_runs; r++) {
		free(s->runs[r].pow);
		free(s->runs[r].excess);
	}
	free(s->keys);
	free(s->htab);
	free(s->orders);
	free(s->envelope);
	free(s->named);
	free(s->runs);
	json_decref(s->made_with);
	free(s);
}

static size_t hash_of(const char *k)
{
	size_t h = 1469598103934665603u;

	while (*k)
		h = (h ^ (unsigned char)*k++) * 1099511628211u;
	return h;
}

/* (Re)build the hash table for n keys: open addressing, at most half full. */
static int rehash(struct gw_signatures *s, size_t n)
{
	size_t cap = 64;
	int *t;

	while (cap < 2 * n)
		cap *= 2;
	if (cap <= s->hcap && s->htab)
		return 0;
	t = malloc(cap * sizeof *t);
	if (!t)
		return -ENOMEM;
	for (size_t i = 0; i < cap; i++)
		t[i] = -1;
	for (size_t k = 0; k < s->n_keys; k++) {
		size_t h = hash_of(s->keys[k]) & (cap - 1);

		while (t[h] >= 0)
			h = (h + 1) & (cap - 1);
		t[h] = (int)k;
	}
	free(s->htab);
	s->htab = t;
	s->hcap = cap;
	return 0;
}

int gw_sig_key_index(const struct gw_signatures *s, const char *key)
{
	if (s->htab) {
		for (size_t h = hash_of(key) & (s->hcap - 1); s->htab[h] >= 0;
		     h = (h + 1) & (s->hcap - 1))
			if (strcmp(s->keys[s->htab[h]], key) == 0)
				return s->htab[h];
		return -1;
	}
	for (size_t i = 0; i < s->n_keys; i++)
		if (strcmp(s->keys[i], key) == 0)
			return (int)i;
	return -1;
}

/* Add key (with its order) if new; every run's arrays grow with it. */
static int add_key(struct gw_signatures *s, const char *key, double order)
{
	int i = gw_sig_key_index(s, key);
	const size_t n = s->n_keys + 1;

	if (i >= 0)
		return i;
	char **k = realloc(s->keys, n * sizeof *k);

	if (!k)
		return -ENOMEM;
	s->keys = k;
	double *o = realloc(s->orders, n * sizeof *o);

	if (!o)
		return -ENOMEM;
	s->orders = o;
	bool *e = realloc(s->envelope, n * sizeof *e), *nm;

	if (!e)
		return -ENOMEM;
	s->envelope = e;
	nm = realloc(s->named, n * sizeof *nm);
	if (!nm)
		return -ENOMEM;
	s->named = nm;
	for (size_t r = 0; r < s->n_runs; r++) {
		double *a = realloc(s->runs[r].pow, n * sizeof *a), *b;

		if (!a)
			return -ENOMEM;
		s->runs[r].pow = a;
		b = realloc(s->runs[r].excess, n * sizeof *b);
		if (!b)
			return -ENOMEM;
		s->runs[r].excess = b;
		a[n - 1] = NAN;
		b[n - 1] = 0;
	}
	k[n - 1] = strdup(key);
	if (!k[n - 1])
		return -ENOMEM;
	o[n - 1] = order;
	e[n - 1] = strncmp(key, "env.", 4) == 0;
	nm[n - 1] = key[0] != 'o';
	if (rehash(s, n) < 0)
		return -ENOMEM;
	s->n_keys = n;
	{
		size_t h = hash_of(key) & (s->hcap - 1);

		while (s->htab[h] >= 0)
			h = (h + 1) & (s->hcap - 1);
		s->htab[h] = (int)(n - 1);
	}
	return (int)(n - 1);
}

static long gcd_l(long a, long b)
{
	while (b) {
		const long t = a % b;

		a = b;
		b = t;
	}
	return a;
}

int gw_sig_resolution_revs(const struct gw_gearbox *g)
{
	const long zs = g->zs > 0 ? g->zs : 1, zp = g->zp > 0 ? g->zp : 1, zr = g->zr > 0 ? g->zr : 1;
	const long a = zs / gcd_l(zr, zs), b = zp / gcd_l(zr, zp);
	long r = a / gcd_l(a, b) * b;

	if (r < 1)
		r = 1;
	while (r < 16)
		r *= 2;
	return r > 4096 ? 4096 : (int)r;
}

/* Add the power p of key to the block (mean over sensors: sums, then divided); at slot *at
 * when at is given and holds one (a bin's, found without a search), else found by name. */
static void block_add(struct gw_sig_block *b, size_t *cnt, const char *key, double order,
		      double p, size_t *at)
{
	size_t i;

	if (at && *at < b->n) {
		i = *at;
	} else if (at) {
		i = b->n;
	} else {
		for (i = 0; i < b->n; i++)
			if (strcmp(b->line[i].key, key) == 0)
				break;
	}
	if (i == b->n) {
		if (at)
			*at = i;
		if (b->n >= GW_SIG_BLOCK_MAX)
			return;
		snprintf(b->line[i].key, sizeof b->line[i].key, "%s", key);
		b->line[i].order = order;
		b->line[i].pow = 0;
		cnt[i] = 0;
		b->n++;
	}
	b->line[i].pow += p;
	cnt[i]++;
}

static int cmp_double(const void *a, const void *b)
{
	const double x = *(const double *)a, y = *(const double *)b;

	return (x > y) - (x < y);
}

/* The rectangular spectrum's bins well above its noise, except those a family line of the
 * block already holds. */
static void add_bins(const struct gw_analysis_result *r, const struct gw_accel_result *a,
		     double t2, struct gw_sig_block *out, size_t *cnt, size_t *slot, size_t n_slot,
		     size_t named)
{
	const double c_per_ref = r->carrier_revs > 0 ? r->ref_revs / r->carrier_revs : 1;
	const size_t nb = a->n_order_bins;
	double *xs, med, lim;
	char key[GW_SIG_KEY_MAX];

	if (!a->order_amp_rect || nb < 8 || !(r->order_step > 0))
		return;
	xs = malloc(nb * sizeof *xs);
	if (!xs)
		return;
	for (size_t i = 0; i < nb; i++)
		xs[i] = a->order_amp_rect[i] * a->order_amp_rect[i];
	qsort(xs, nb, sizeof *xs, cmp_double);
	/* the noise: a low quantile (a spall's comb fills every other bin of a block that
	 * resolves it, so the median is often a line) */
	med = xs[nb / 10];
	free(xs);
	lim = med * pow(10, GW_SIG_BIN_OVER_NOISE_DB / 10.0);
	for (size_t i = 1; i < nb && i < n_slot; i++) {
		const double p = a->order_amp_rect[i] * a->order_amp_rect[i];
		const double order = (double)i * r->order_step * c_per_ref;
		bool held = false;

		if (!(p > lim))
			continue;
		for (size_t q = 0; q < named && !held; q++)
			held = fabs(out->line[q].order - order) < 1e-6;
		if (held)
			continue;
		snprintf(key, sizeof key, "o%.6g", order);
		block_add(out, cnt, key, order, p / t2, &slot[i]);
	}
}

void gw_sig_block_from_result(const struct gw_analysis_result *r, struct gw_sig_block *out)
{
	size_t *cnt = calloc(GW_SIG_BLOCK_MAX, sizeof *cnt), *slot = NULL, n_slot = 0, named;
	char key[GW_SIG_KEY_MAX];

	out->n = 0;
	for (size_t s = 0; s < r->n_accel; s++)
		n_slot = r->accel[s].n_order_bins > n_slot ? r->accel[s].n_order_bins : n_slot;
	slot = malloc((n_slot + 1) * sizeof *slot);
	if (!cnt || !slot) {
		free(cnt);
		free(slot);
		return;
	}
	for (size_t i = 0; i < n_slot; i++)
		slot[i] = SIZE_MAX;
	/* the named lines first (every sensor has the same), then the bins */
	for (size_t s = 0; s < r->n_accel; s++) {
		const struct gw_accel_result *a = &r->accel[s];
		const double t2 = a->gear.tsa_rms * a->gear.tsa_rms;

		if (!a->has_tsa || !(t2 > 0))
			continue;
		for (int f = 0; f < GW_FAMILY_COUNT; f++)
			for (size_t i = 0; i < a->family[f].n_lines; i++) {
				const struct gw_sideband_line *l = &a->family[f].line[i];

				gw_dfeat_line_key(gw_family_name((enum gw_family)f), l, key, sizeof key);
				block_add(out, cnt, key, l->carrier_order, l->amp * l->amp / t2, NULL);
			}
		for (int e = 0; e < GW_ANALYSIS_ENV_LINES; e++) {
			const struct gw_env_line *l = &a->env[e];

			if (!l->what)
				continue;
			snprintf(key, sizeof key, "env.%s%d", l->what, l->harmonic);
			block_add(out, cnt, key, l->order / (r->ref == GW_SHAFT_CARRIER ? 1 :
				  (r->carrier_revs > 0 ? r->ref_revs / r->carrier_revs : 1)),
				  l->amp * l->amp / t2, NULL);
		}
	}
	named = out->n;
	for (size_t s = 0; s < r->n_accel; s++) {
		const struct gw_accel_result *a = &r->accel[s];
		const double t2 = a->gear.tsa_rms * a->gear.tsa_rms;

		if (a->has_tsa && t2 > 0)
			add_bins(r, a, t2, out, cnt, slot, n_slot, named);
	}
	for (size_t i = 0; i < out->n; i++)
		out->line[i].pow /= (double)cnt[i];
	free(cnt);
	free(slot);
}

int gw_sig_add_run(struct gw_signatures *s, enum gw_sig_cond cond, double spall_severity,
		   double crack_severity, double rpm, double load_nm,
		   const struct gw_sig_block *blocks, size_t n_blocks)
{
	struct gw_sig_run *runs, *run;
	double *sum = NULL;
	size_t *cnt = NULL;
	int r = -ENOMEM;

	/* register every key first: the run arrays are sized by n_keys */
	for (size_t b = 0; b < n_blocks; b++)
		for (size_t i = 0; i < blocks[b].n; i++) {
			r = add_key(s, blocks[b].line[i].key, blocks[b].line[i].order);
			if (r < 0)
				return r;
		}
	runs = realloc(s->runs, (s->n_runs + 1) * sizeof *runs);
	if (!runs)
		return -ENOMEM;
	s->runs = runs;
	run = &runs[s->n_runs];
	memset(run, 0, sizeof *run);
	run->cond = cond;
	run->spall_severity = spall_severity;
	run->crack_severity = crack_severity;
	run->rpm = rpm;
	run->load_nm = load_nm;
	run->blocks = n_blocks;
	run->pow = malloc((s->n_keys + 1) * sizeof *run->pow);
	run->excess = malloc((s->n_keys + 1) * sizeof *run->excess);
	sum = calloc(s->n_keys + 1, sizeof *sum);
	cnt = calloc(s->n_keys + 1, sizeof *cnt);
	if (!run->pow || !run->excess || !sum || !cnt) {
		free(run->pow);
		free(run->excess);
		r = -ENOMEM;
		goto cleanup;
	}
	for (size_t b = 0; b < n_blocks; b++)
		for (size_t i = 0; i < blocks[b].n; i++) {
			const int k = gw_sig_key_index(s, blocks[b].line[i].key);

			if (!isfinite(blocks[b].line[i].pow))
				continue;
			sum[k] += blocks[b].line[i].pow;
			cnt[k]++;
		}
	for (size_t k = 0; k < s->n_keys; k++) {
		run->pow[k] = cnt[k] ? sum[k] / (double)cnt[k] : NAN;
		run->excess[k] = 0;
	}
	s->n_runs++;
	r = 0;
cleanup:
	free(sum);
	free(cnt);
	return r;
}

static const struct gw_sig_run *healthy_at(const struct gw_signatures *s, double rpm,
					   double load_nm)
{
	for (size_t r = 0; r < s->n_runs; r++)
		if (s->runs[r].cond == GW_SIG_HEALTHY && s->runs[r].rpm == rpm &&
		    s->runs[r].load_nm == load_nm)
			return &s->runs[r];
	return NULL;
}

int gw_sig_finish(struct gw_signatures *s)
{
	for (size_t r = 0; r < s->n_runs; r++) {
		struct gw_sig_run *run = &s->runs[r];
		const struct gw_sig_run *h = healthy_at(s, run->rpm, run->load_nm);

		if (!h)
			return -ENOENT;
		for (size_t k = 0; k < s->n_keys; k++) {
			const double e = run->pow[k] - h->pow[k];

			/* a line the fault at least doubles: below, the two runs' noise differs more
			 * than the fault adds, and summed over the bins an analysis of coarser
			 * blocks reads at once, that noise would look like a fault everywhere */
			run->excess[k] = run->cond != GW_SIG_HEALTHY && e > h->pow[k] ? e : 0;
			if (run->cond != GW_SIG_HEALTHY && isfinite(run->pow[k]) && !isfinite(h->pow[k]))
				run->excess[k] = run->pow[k];
		}
	}
	return 0;
}

int gw_sig_save(const struct gw_signatures *s, const char *path, char err[GW_ERR_MAX])
{
	json_t *root = json_object(), *keys = json_array(), *runs = json_array();
	int r = -ENOMEM;

	if (!root || !keys || !runs)
		goto cleanup;
	for (size_t k = 0; k < s->n_keys; k++)
		json_array_append_new(keys, json_string(s->keys[k]));
	for (size_t i = 0; i < s->n_runs; i++) {
		const struct gw_sig_run *run = &s->runs[i];
		double *lv = malloc((s->n_keys + 1) * sizeof *lv), *ex = malloc((s->n_keys + 1) * sizeof *ex);

		if (!lv || !ex) {
			free(lv);
			free(ex);
			goto cleanup;
		}
		for (size_t k = 0; k < s->n_keys; k++) {
			/* 0.01 dB is far below any spread the fit uses, and keeps the file small */
			lv[k] = run->pow[k] > 0 ? round(1000 * log10(run->pow[k])) / 100 : NAN;
			ex[k] = run->excess[k] > 0 ? round(1000 * log10(run->excess[k])) / 100 : NAN;
		}
		/* a healthy run's levels, a fault run's excess: what the diagnosis uses */
		const bool healthy = run->cond == GW_SIG_HEALTHY;

		json_array_append_new(runs, json_pack("{s:s, s:f, s:f, s:f, s:f, s:I, s:o}",
			"condition", gw_sig_cond_name(run->cond), "spall_severity",
			run->spall_severity, "crack_severity", run->crack_severity, "rpm", run->rpm,
			"load_nm", run->load_nm, "blocks", (json_int_t)run->blocks,
			healthy ? "level_db" : "excess_db",
			gw_gbjson_numbers_new(healthy ? lv : ex, s->n_keys)));
		free(lv);
		free(ex);
	}
	json_object_set_new(root, "format", json_string(FORMAT));
	json_object_set_new(root, "version", json_integer(VERSION));
	json_object_set_new(root, "gearbox", gw_gbjson_new(&s->gb));
	if (s->made_with)
		json_object_set(root, "made_with", s->made_with);
	json_object_set(root, "keys", keys);
	json_object_set_new(root, "orders", gw_gbjson_numbers_new(s->orders, s->n_keys));
	json_object_set(root, "runs", runs);
	r = gw_gbjson_write(root, path, "signatures", err);
cleanup:
	if (r == -ENOMEM)
		snprintf(err, GW_ERR_MAX, "%.300s: out of memory", path);
	json_decref(root);
	json_decref(keys);
	json_decref(runs);
	return r;
}

int gw_sig_load(const char *path, const struct gw_gearbox *g, struct gw_signatures **out,
		char err[GW_ERR_MAX])
{
	json_error_t jerr;
	json_t *root = json_load_file(path, JSON_REJECT_DUPLICATES, &jerr), *keys, *runs;
	const char *format = NULL;
	json_int_t version = 0;
	struct gw_signatures *s = NULL;
	int r = -EINVAL;

	if (!root) {
		snprintf(err, GW_ERR_MAX, "%.300s:%d: signatures: %s", path, jerr.line, jerr.text);
		return -EINVAL;
	}
	if (json_unpack(root, "{s:s, s:I}", "format", &format, "version", &version) < 0 ||
	    strcmp(format, FORMAT) != 0) {
		snprintf(err, GW_ERR_MAX, "%.300s: not a gearwatch signature file (expected "
			 "\"format\": \"" FORMAT "\", made by gearwatch signatures)", path);
		goto cleanup;
	}
	if (version != VERSION) {
		snprintf(err, GW_ERR_MAX, "%.100s: signature version %lld, this gearwatch reads "
			 "version %d%s: make the file again with `gearwatch signatures -c CONFIG "
			 "-o %.100s` (about 3 minutes)", path, (long long)version, VERSION,
			 version == 1 ? " (version 1 held dB per key, valid only for the block length "
			 "it was made with)" : "", path);
		goto cleanup;
	}
	if (gw_gbjson_check(root, g, path, "signatures", err) < 0)
		goto cleanup;
	keys = json_object_get(root, "keys");
	runs = json_object_get(root, "runs");
	if (!json_is_array(keys) || !json_is_array(runs)) {
		snprintf(err, GW_ERR_MAX, "%.300s: signatures: expected arrays \"keys\" and \"runs\"",
			 path);
		goto cleanup;
	}
	r = -ENOMEM;
	if (gw_sig_new(g, &s) < 0)
		goto cleanup;
	s->made_with = json_incref(json_object_get(root, "made_with"));
	if (json_is_number(json_object_get(s->made_with, "block_carrier_revs")) &&
	    json_number_value(json_object_get(s->made_with, "block_carrier_revs")) > 0)
		s->block_revs = json_number_value(json_object_get(s->made_with, "block_carrier_revs"));
	s->keys = calloc(json_array_size(keys) + 1, sizeof *s->keys);
	s->orders = calloc(json_array_size(keys) + 1, sizeof *s->orders);
	s->envelope = calloc(json_array_size(keys) + 1, sizeof *s->envelope);
	s->named = calloc(json_array_size(keys) + 1, sizeof *s->named);
	s->runs = calloc(json_array_size(runs) + 1, sizeof *s->runs);
	if (!s->keys || !s->orders || !s->envelope || !s->named || !s->runs)
		goto cleanup;
	r = -EINVAL;
	for (size_t k = 0; k < json_array_size(keys); k++) {
		const char *key = json_string_value(json_array_get(keys, k));

		if (!key) {
			snprintf(err, GW_ERR_MAX, "%.300s: signatures: keys[%zu] is not a string", path, k);
			goto cleanup;
		}
		s->keys[k] = strdup(key);
		if (!s->keys[k]) {
			r = -ENOMEM;
			goto cleanup;
		}
		s->envelope[k] = strncmp(key, "env.", 4) == 0;
		s->named[k] = key[0] != 'o';
		s->n_keys++;
	}
	if (rehash(s, s->n_keys) < 0) {
		r = -ENOMEM;
		goto cleanup;
	}
	if (gw_gbjson_numbers_read(json_object_get(root, "orders"), s->n_keys, s->orders) < 0) {
		snprintf(err, GW_ERR_MAX, "%.300s: signatures: \"orders\" must hold %zu numbers", path,
			 s->n_keys);
		goto cleanup;
	}
	for (size_t i = 0; i < json_array_size(runs); i++) {
		struct gw_sig_run *run = &s->runs[i];
		const char *cond = NULL;
		json_int_t blocks = 0;
		int c;

		run->pow = malloc((s->n_keys + 1) * sizeof *run->pow);
		run->excess = malloc((s->n_keys + 1) * sizeof *run->excess);
		s->n_runs++;
		if (!run->pow || !run->excess) {
			r = -ENOMEM;
			goto cleanup;
		}
		const json_t *jr = json_array_get(runs, i);

		if (json_unpack((json_t *)jr, "{s:s, s:F, s:F, s:F, s:F, s:I}",
				"condition", &cond, "spall_severity", &run->spall_severity,
				"crack_severity", &run->crack_severity, "rpm", &run->rpm, "load_nm",
				&run->load_nm, "blocks", &blocks) < 0) {
			snprintf(err, GW_ERR_MAX, "%.300s: signatures: runs[%zu] must hold condition, "
				 "spall_severity, crack_severity, rpm, load_nm and blocks", path, i);
			goto cleanup;
		}
		for (c = 0; c < GW_SIG_COND_COUNT; c++)
			if (strcmp(cond, cond_names[c]) == 0)
				break;
		if (c == GW_SIG_COND_COUNT) {
			snprintf(err, GW_ERR_MAX, "%.300s: signatures: runs[%zu]: condition '%s' is not "
				 "healthy, spall, crack or combined", path, i, cond);
			goto cleanup;
		}
		/* a healthy run holds its levels, a fault run its excess (what the diagnosis uses) */
		const bool healthy = c == GW_SIG_HEALTHY;

		if (gw_gbjson_numbers_read(json_object_get(jr, healthy ? "level_db" : "excess_db"),
					   s->n_keys, healthy ? run->pow : run->excess) < 0) {
			snprintf(err, GW_ERR_MAX, "%.300s: signatures: runs[%zu] (%s) must hold %s of "
				 "%zu numbers or nulls", path, i, cond, healthy ? "level_db" : "excess_db",
				 s->n_keys);
			goto cleanup;
		}
		for (size_t k = 0; k < s->n_keys; k++) {
			run->pow[k] = healthy && isfinite(run->pow[k]) ? pow(10, run->pow[k] / 10) : NAN;
			run->excess[k] = !healthy && isfinite(run->excess[k]) ?
					 pow(10, run->excess[k] / 10) : 0;
		}
		run->cond = (enum gw_sig_cond)c;
		run->blocks = (size_t)blocks;
	}
	*out = s;
	s = NULL;
	r = 0;
cleanup:
	if (r == -ENOMEM)
		snprintf(err, GW_ERR_MAX, "%.300s: out of memory", path);
	gw_sig_free(s);
	json_decref(root);
	return r;
}

int gw_sig_nearest_op(const struct gw_signatures *s, double rpm, double load_nm,
		      double *op_rpm, double *op_load_nm)
{
	double best_load = NAN, best_rpm = NAN;
	size_t best_count = 0;

	if (!s->n_runs)
		return -ENOENT;
	for (size_t i = 0; i < s->n_runs; i++) {
		const double l = s->runs[i].load_nm;

		if (isnan(load_nm)) {
			size_t count = 0;

			for (size_t j = 0; j < s->n_runs; j++)
				count += s->runs[j].load_nm == l;
			if (count > best_count) {
				best_count = count;
				best_load = l;
			}
		} else if (isnan(best_load) || fabs(l - load_nm) < fabs(best_load - load_nm)) {
			best_load = l;
		}
	}
	for (size_t i = 0; i < s->n_runs; i++)
		if (s->runs[i].load_nm == best_load && s->runs[i].cond == GW_SIG_HEALTHY &&
		    (isnan(best_rpm) || fabs(s->runs[i].rpm - rpm) < fabs(best_rpm - rpm)))
			best_rpm = s->runs[i].rpm;
	if (isnan(best_rpm))
		return -ENOENT;
	*op_rpm = best_rpm;
	*op_load_nm = best_load;
	return 0;
}

static double sev_of(const struct gw_sig_run *r)
{
	return r->cond == GW_SIG_CRACK ? r->crack_severity : r->spall_severity;
}

size_t gw_sig_runs_at(const struct gw_signatures *s, enum gw_sig_cond cond, double op_rpm,
		      double op_load_nm, const struct gw_sig_run **out, size_t max)
{
	size_t n = 0;

	for (size_t i = 0; i < s->n_runs && n < max; i++) {
		const struct gw_sig_run *r = &s->runs[i];

		if (r->cond != cond || r->rpm != op_rpm || r->load_nm != op_load_nm)
			continue;
		size_t j = n++;

		/* insertion by severity */
		while (j > 0 && sev_of(out[j - 1]) > sev_of(r)) {
			out[j] = out[j - 1];
			j--;
		}
		out[j] = r;
	}
	return n;
}

/* The Hann window's amplitude response at x bins, 1 at 0 */
static double hann_response(double x)
{
	x = fabs(x);
	if (x < 1e-9)
		return 1;
	if (fabs(x - 1) < 1e-6)
		return 0.5;
	return fabs(sin(M_PI * x) / (M_PI * x) / (1 - x * x));
}

double gw_sig_weight(const struct gw_signatures *s, int key, int j, double bins_per_order,
		     bool on_bin)
{
	double x, frac;

	if (key == j)
		return 1;
	if (s->envelope[key] != s->envelope[j])
		return 0;
	x = (s->orders[j] - s->orders[key]) * bins_per_order;
	if (s->envelope[key] || !on_bin) {
		const double r = hann_response(x);

		return r * r;
	}
	frac = fabs(x - round(x));
	if (frac < 1e-3)
		return fabs(x) < 1e-3 ? 1 : 0;
	/* rectangular window: sinc leakage of a line between bins */
	const double r = sin(M_PI * frac) / (M_PI * fabs(x));

	return r * r;
}
