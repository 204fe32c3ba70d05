#include "featref.h"

#include <errno.h>
#include <jansson.h>
#include <stdio.h>
#include <stdlib.h>

struct gw_featref {
	json_t *features;
};

int gw_featref_load(const char *path, struct gw_featref **out, char err[GW_ERR_MAX])
{
	json_error_t jerr;
	json_t *root = json_load_file(path, JSON_REJECT_DUPLICATES, &jerr), *f;
	struct gw_featref *b;
	size_t numbers = 0;

	if (!root) {
		snprintf(err, GW_ERR_MAX, "%.300s:%d: [baseline] path: %s", path, jerr.line, jerr.text);
		return -EINVAL;
	}
	f = json_object_get(root, "features");
	if (!json_is_object(f))
		f = root;
	for (void *it = json_object_iter(f); it; it = json_object_iter_next(f, it))
		numbers += json_is_number(json_object_iter_value(it));
	if (!numbers) {
		snprintf(err, GW_ERR_MAX, "%.300s: [baseline] path: expected an object of feature "
			 "names to numbers (or a features message)", path);
		json_decref(root);
		return -EINVAL;
	}
	b = calloc(1, sizeof *b);
	if (!b) {
		json_decref(root);
		return -ENOMEM;
	}
	b->features = json_incref(f);
	json_decref(root);
	*out = b;
	return 0;
}

void gw_featref_free(struct gw_featref *b)
{
	if (!b)
		return;
	json_decref(b->features);
	free(b);
}

int gw_featref_get(const struct gw_featref *b, const char *name, double *value)
{
	json_t *v = json_object_get(b->features, name);

	if (!json_is_number(v))
		return -ENOENT;
	*value = json_number_value(v);
	return 0;
}
