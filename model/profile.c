#include "profile.h"

#include <ctype.h>
#include <stdbool.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAX_RPM 100000.0

struct gw_profile {
	char spec[256];
	size_t n;
	double *t_s, *rpm, *revs; /* knots; revs turned at each knot */
	double natural_s;
};

static int add_knot(struct gw_profile *p, size_t *cap, double t, double rpm)
{
	if (p->n == *cap) {
		size_t ncap = *cap ? *cap * 2 : 16;
		double *t2 = realloc(p->t_s, ncap * sizeof *t2);

		if (!t2)
			return -ENOMEM;
		p->t_s = t2;
		double *r2 = realloc(p->rpm, ncap * sizeof *r2);

		if (!r2)
			return -ENOMEM;
		p->rpm = r2;
		*cap = ncap;
	}
	p->t_s[p->n] = t;
	p->rpm[p->n] = rpm;
	p->n++;
	return 0;
}

static int parse_num(const char *s, double *v)
{
	char *end;

	errno = 0;
	*v = strtod(s, &end);
	return end != s && !*end && !errno && isfinite(*v) ? 0 : -EINVAL;
}

static bool blank(const char *s)
{
	for (; *s; s++)
		if (!isspace((unsigned char)*s))
			return false;
	return true;
}

/* Split "a,b" (blanks around either allowed) into two trimmed fields. */
static int split2(char *line, char **a, char **b)
{
	char *comma = strchr(line, ',');

	if (!comma || strchr(comma + 1, ','))
		return -EINVAL;
	*comma = '\0';
	*a = line;
	*b = comma + 1;
	for (char **f = a; f; f = f == a ? b : NULL) {
		while (isspace((unsigned char)**f))
			(*f)++;
		char *e = *f + strlen(*f);

		while (e > *f && isspace((unsigned char)e[-1]))
			*--e = '\0';
	}
	return 0;
}

static int read_csv(struct gw_profile *p, const char *path, char err[GW_ERR_MAX])
{
	FILE *f = fopen(path, "re");
	char line[512];
	size_t cap = 0;
	int lineno = 0, r = 0;
	bool seen_data = false;

	if (!f) {
		r = -errno;
		snprintf(err, GW_ERR_MAX, "%s: cannot open: %s", path, strerror(errno));
		return r;
	}
	while (fgets(line, sizeof line, f)) {
		char *a, *b;
		double t, rpm;
		size_t len = strlen(line);

		lineno++;
		if (len + 1 == sizeof line && line[len - 1] != '\n') {
			snprintf(err, GW_ERR_MAX, "%s:%d: line longer than %zu characters", path,
				 lineno, sizeof line - 2);
			r = -EINVAL;
			goto out;
		}
		line[strcspn(line, "\r\n")] = '\0';
		if (blank(line) || line[strspn(line, " \t")] == '#')
			continue;
		if (split2(line, &a, &b) < 0) {
			snprintf(err, GW_ERR_MAX, "%s:%d: expected two comma-separated fields "
				 "'time_s,rpm'", path, lineno);
			r = -EINVAL;
			goto out;
		}
		if (parse_num(a, &t) < 0 || parse_num(b, &rpm) < 0) {
			/* the first content line may be a header such as "time_s,rpm" */
			if (!seen_data && parse_num(a, &t) < 0 && parse_num(b, &rpm) < 0) {
				seen_data = true;
				continue;
			}
			snprintf(err, GW_ERR_MAX, "%s:%d: expected numbers 'time_s,rpm', got '%s,%s'",
				 path, lineno, a, b);
			r = -EINVAL;
			goto out;
		}
		seen_data = true;
		if (t < 0 || (p->n && t <= p->t_s[p->n - 1])) {
			snprintf(err, GW_ERR_MAX, "%s:%d: time %g s must be >= 0 and greater than the "
				 "previous row's", path, lineno, t);
			r = -EINVAL;
			goto out;
		}
		if (rpm < 0 || rpm > MAX_RPM) {
			snprintf(err, GW_ERR_MAX, "%s:%d: speed %g rpm is out of range [0, %g]", path,
				 lineno, rpm, MAX_RPM);
			r = -EINVAL;
			goto out;
		}
		r = add_knot(p, &cap, t, rpm);
		if (r < 0) {
			snprintf(err, GW_ERR_MAX, "%s: out of memory", path);
			goto out;
		}
	}
	if (ferror(f)) {
		snprintf(err, GW_ERR_MAX, "%s: read error", path);
		r = -EIO;
	} else if (p->n == 0) {
		snprintf(err, GW_ERR_MAX, "%s: no 'time_s,rpm' rows", path);
		r = -EINVAL;
	}
out:
	fclose(f);
	return r;
}

static int parse_fields(const char *s, double *v, int n)
{
	char buf[256];
	char *save = NULL, *tok;
	int i = 0;

	if (strlen(s) >= sizeof buf)
		return -EINVAL;
	snprintf(buf, sizeof buf, "%s", s);
	for (tok = strtok_r(buf, ":", &save); tok; tok = strtok_r(NULL, ":", &save)) {
		if (i >= n || parse_num(tok, &v[i]) < 0)
			return -EINVAL;
		i++;
	}
	/* "ramp:1::2" collapses empty fields in strtok; count the colons instead */
	int colons = 0;

	for (const char *c = s; *c; c++)
		colons += *c == ':';
	return i == n && colons == n - 1 ? 0 : -EINVAL;
}

int gw_profile_parse(const char *spec, struct gw_profile **out, char err[GW_ERR_MAX])
{
	struct gw_profile *p = calloc(1, sizeof *p);
	size_t cap = 0;
	double v[3];
	int r = 0;

	err[0] = '\0';
	*out = NULL;
	if (!p)
		return -ENOMEM;
	snprintf(p->spec, sizeof p->spec, "%s", spec);
	if (strncmp(spec, "steady:", 7) == 0) {
		if (parse_fields(spec + 7, v, 1) < 0 || v[0] < 0 || v[0] > MAX_RPM) {
			snprintf(err, GW_ERR_MAX, "profile '%s': expected steady:RPM with 0 <= RPM <= %g",
				 spec, MAX_RPM);
			r = -EINVAL;
			goto fail;
		}
		r = add_knot(p, &cap, 0, v[0]);
	} else if (strncmp(spec, "ramp:", 5) == 0) {
		if (parse_fields(spec + 5, v, 3) < 0 || v[0] < 0 || v[0] > MAX_RPM || v[1] < 0 ||
		    v[1] > MAX_RPM || !(v[2] > 0) || v[2] > 1e6) {
			snprintf(err, GW_ERR_MAX, "profile '%s': expected ramp:RPM0:RPM1:SECONDS with "
				 "speeds in [0, %g] rpm and 0 < SECONDS <= 1e6", spec, MAX_RPM);
			r = -EINVAL;
			goto fail;
		}
		r = add_knot(p, &cap, 0, v[0]);
		if (!r)
			r = add_knot(p, &cap, v[2], v[1]);
		p->natural_s = v[2];
	} else if (strncmp(spec, "csv:", 4) == 0 && spec[4]) {
		r = read_csv(p, spec + 4, err);
		if (r < 0)
			goto fail;
		p->natural_s = p->t_s[p->n - 1];
	} else {
		snprintf(err, GW_ERR_MAX, "profile '%s': expected steady:RPM, "
			 "ramp:RPM0:RPM1:SECONDS or csv:FILE", spec);
		r = -EINVAL;
		goto fail;
	}
	if (r < 0)
		goto fail;
	p->revs = malloc(p->n * sizeof *p->revs);
	if (!p->revs) {
		r = -ENOMEM;
		goto fail;
	}
	p->revs[0] = p->rpm[0] / 60.0 * p->t_s[0];
	for (size_t i = 1; i < p->n; i++)
		p->revs[i] = p->revs[i - 1] +
			(p->rpm[i - 1] + p->rpm[i]) / 120.0 * (p->t_s[i] - p->t_s[i - 1]);
	*out = p;
	return 0;
fail:
	if (r == -ENOMEM && !err[0])
		snprintf(err, GW_ERR_MAX, "profile '%s': out of memory", spec);
	gw_profile_free(p);
	return r;
}

void gw_profile_free(struct gw_profile *p)
{
	if (!p)
		return;
	free(p->t_s);
	free(p->rpm);
	free(p->revs);
	free(p);
}

const char *gw_profile_spec(const struct gw_profile *p)
{
	return p->spec;
}

double gw_profile_natural_duration_s(const struct gw_profile *p)
{
	return p->natural_s;
}

double gw_profile_max_rpm(const struct gw_profile *p)
{
	double m = 0;

	for (size_t i = 0; i < p->n; i++)
		if (p->rpm[i] > m)
			m = p->rpm[i];
	return m;
}

/* The knot interval holding t (t >= t_s[0]): the hint and its successor first (increasing
 * queries), else a binary search, so that long CSV tables stay cheap. */
static size_t segment_search(const struct gw_profile *p, double t, size_t *cursor)
{
	size_t i = cursor && *cursor < p->n ? *cursor : 0;

	for (int tries = 0; tries < 2 && i < p->n; tries++, i++)
		if (t >= p->t_s[i] && (i + 1 >= p->n || t < p->t_s[i + 1]))
			goto found;
	size_t lo = 0, hi = p->n - 1; /* t_s[lo] <= t; find the last such knot */

	while (lo < hi) {
		const size_t mid = lo + (hi - lo + 1) / 2;

		if (p->t_s[mid] <= t)
			lo = mid;
		else
			hi = mid - 1;
	}
	i = lo;
found:
	if (cursor)
		*cursor = i;
	return i;
}

/* The segment holding t; the cursor's own tried inline first: the model asks at every step
 * and every sample, and it is almost always there. */
static inline size_t segment(const struct gw_profile *p, double t, size_t *cursor)
{
	const size_t i = cursor ? *cursor : p->n;

	if (i < p->n && t >= p->t_s[i] && (i + 1 >= p->n || t < p->t_s[i + 1]))
		return i;
	return segment_search(p, t, cursor);
}

double gw_profile_rpm(const struct gw_profile *p, double t_s)
{
	if (t_s <= p->t_s[0])
		return p->rpm[0];
	size_t i = segment(p, t_s, NULL);

	if (i + 1 >= p->n)
		return p->rpm[p->n - 1];
	const double u = (t_s - p->t_s[i]) / (p->t_s[i + 1] - p->t_s[i]);

	return p->rpm[i] + u * (p->rpm[i + 1] - p->rpm[i]);
}

double gw_profile_revs(const struct gw_profile *p, double t_s, size_t *cursor)
{
	if (t_s <= p->t_s[0])
		return p->rpm[0] / 60.0 * t_s;
	const size_t i = segment(p, t_s, cursor);
	const double dt = t_s - p->t_s[i];

	if (i + 1 >= p->n)
		return p->revs[i] + p->rpm[i] / 60.0 * dt;
	const double slope = (p->rpm[i + 1] - p->rpm[i]) / (p->t_s[i + 1] - p->t_s[i]);

	return p->revs[i] + (p->rpm[i] * dt + 0.5 * slope * dt * dt) / 60.0;
}
