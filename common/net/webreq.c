#include "webreq.h"

#include <errno.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

/* The last millisecond of year 9999: ISO 8601's four-digit years, and far below INT64_MAX so
 * that sums of times never overflow. */
#define TIME_MAX_MS 253402300799999LL

static const char time_expected[] =
	"expected milliseconds since 1970, an ISO 8601 UTC time (2026-05-01T12:00:00Z), now or "
	"a time before now (-1h, -7d)";

__attribute__((format(printf, 3, 4)))
static int refuse(struct gw_webreq_err *e, const char *param, const char *fmt, ...)
{
	va_list ap;

	snprintf(e->param, sizeof e->param, "%s", param);
	va_start(ap, fmt);
	vsnprintf(e->msg, sizeof e->msg, fmt, ap);
	va_end(ap);
	return -EINVAL;
}

static int hexval(char c)
{
	if (c >= '0' && c <= '9')
		return c - '0';
	if (c >= 'a' && c <= 'f')
		return c - 'a' + 10;
	if (c >= 'A' && c <= 'F')
		return c - 'A' + 10;
	return -1;
}

int gw_webreq_unescape(const char *in, size_t len, bool plus_is_space, char *out, size_t size)
{
	size_t o = 0;

	if (size == 0)
		return -E2BIG;
	for (size_t i = 0; i < len; i++) {
		unsigned char c = (unsigned char)in[i];

		if (c == '%') {
			int hi, lo;

			if (len - i < 3)
				return -EINVAL;
			hi = hexval(in[i + 1]);
			lo = hexval(in[i + 2]);
			if (hi < 0 || lo < 0)
				return -EINVAL;
			c = (unsigned char)(hi * 16 + lo);
			i += 2;
		} else if (c == '+' && plus_is_space) {
			c = ' ';
		}
		if (c < 0x20 || c == 0x7f)
			return -EINVAL;
		if (o + 1 >= size)
			return -E2BIG;
		out[o++] = (char)c;
	}
	out[o] = '\0';
	return (int)o;
}

static bool param_name_ok(const char *s, size_t len)
{
	if (len == 0 || len >= GW_WEBREQ_NAME_MAX)
		return false;
	for (size_t i = 0; i < len; i++)
		if (!((s[i] >= 'a' && s[i] <= 'z') || (s[i] >= '0' && s[i] <= '9') || s[i] == '_'))
			return false;
	return true;
}

/* The decoded path: no '\\', no empty, "." or ".." segment (but the root "/" alone). */
static int check_path(const char *p, struct gw_webreq_err *e)
{
	if (p[0] != '/')
		return refuse(e, "", "the path must start with '/'");
	if (strchr(p, '\\'))
		return refuse(e, "", "the path must not contain '\\'");
	if (strcmp(p, "/") == 0)
		return 0;
	for (const char *s = p + 1;;) {
		const char *end = strchr(s, '/');
		const size_t n = end ? (size_t)(end - s) : strlen(s);

		/* a trailing '/' makes an empty last segment: refused like "//" */
		if (n == 0 || (n == 1 && s[0] == '.') || (n == 2 && s[0] == '.' && s[1] == '.'))
			return refuse(e, "", "the path must not contain an empty, '.' or '..' segment");
		if (!end)
			return 0;
		s = end + 1;
	}
}

static int parse_param(struct gw_webreq *r, const char *s, size_t len, struct gw_webreq_err *e)
{
	const char *eq = memchr(s, '=', len);
	const size_t nlen = eq ? (size_t)(eq - s) : len;
	struct gw_webreq_param *p;
	char name[GW_WEBREQ_NAME_MAX];
	int n;

	n = gw_webreq_unescape(s, nlen, true, name, sizeof name);
	if (n < 0 || !param_name_ok(name, (size_t)n))
		return refuse(e, "", "a parameter name must be 1-%d of a-z, 0-9 and '_'",
			      GW_WEBREQ_NAME_MAX - 1);
	if (gw_webreq_get(r, name))
		return refuse(e, name, "parameter '%s' given twice; expected it once", name);
	if (r->n == GW_WEBREQ_PARAMS_MAX)
		return refuse(e, name, "more than %d parameters", GW_WEBREQ_PARAMS_MAX);
	p = &r->p[r->n];
	n = eq ? gw_webreq_unescape(eq + 1, len - nlen - 1, true, p->value, sizeof p->value)
	       : gw_webreq_unescape("", 0, true, p->value, sizeof p->value);
	if (n == -E2BIG)
		return refuse(e, name, "parameter '%s': expected at most %d bytes", name,
			      GW_WEBREQ_VALUE_MAX - 1);
	if (n < 0)
		return refuse(e, name, "parameter '%s': a bad %%-escape or a control character; "
			      "expected %%XX with two hex digits", name);
	memcpy(p->name, name, sizeof name);
	r->n++;
	return 0;
}

int gw_webreq_parse(const char *target, size_t len, struct gw_webreq *r, struct gw_webreq_err *e)
{
	const char *hash, *q;
	size_t plen;
	int n;

	memset(r, 0, sizeof *r);
	e->param[0] = e->msg[0] = '\0';
	if (len > GW_WEBREQ_TARGET_MAX)
		return refuse(e, "", "the request target is longer than %d bytes",
			      GW_WEBREQ_TARGET_MAX);
	hash = memchr(target, '#', len);
	if (hash)
		len = (size_t)(hash - target);
	q = memchr(target, '?', len);
	plen = q ? (size_t)(q - target) : len;
	if (plen == 0 || target[0] != '/')
		return refuse(e, "", "the path must start with '/'");
	n = gw_webreq_unescape(target, plen, false, r->path, sizeof r->path);
	if (n == -E2BIG)
		return refuse(e, "", "the path is longer than %d bytes", GW_WEBREQ_PATH_MAX - 1);
	if (n < 0)
		return refuse(e, "", "the path has a bad %%-escape or a control character; "
			      "expected %%XX with two hex digits");
	if (check_path(r->path, e) < 0)
		return -EINVAL;
	if (!q)
		return 0;
	for (const char *s = q + 1, *end = target + len; s < end;) {
		const char *amp = memchr(s, '&', (size_t)(end - s));
		const size_t piece = amp ? (size_t)(amp - s) : (size_t)(end - s);

		if (piece && parse_param(r, s, piece, e) < 0)
			return -EINVAL;
		s += piece + 1;
	}
	return 0;
}

const char *gw_webreq_get(const struct gw_webreq *r, const char *name)
{
	for (size_t i = 0; i < r->n; i++)
		if (strcmp(r->p[i].name, name) == 0)
			return r->p[i].value;
	return NULL;
}

int gw_webreq_only(const struct gw_webreq *r, const char *const *names, struct gw_webreq_err *e)
{
	for (size_t i = 0; i < r->n; i++) {
		bool known = false;
		char list[160] = "";
		size_t used = 0;

		for (size_t k = 0; names[k]; k++)
			known = known || strcmp(names[k], r->p[i].name) == 0;
		if (known)
			continue;
		for (size_t k = 0; names[k] && used < sizeof list; k++) {
			int w = snprintf(list + used, sizeof list - used, "%s%s", k ? ", " : "",
					 names[k]);

			if (w < 0)
				break;
			used += (size_t)w;
		}
		return refuse(e, r->p[i].name, "unknown parameter '%s'; expected %s", r->p[i].name,
			      names[0] ? list : "none");
	}
	return 0;
}

/* Digits only, at most 19 of them (no sign, blank or overflow); 0 or -EINVAL. */
static int digits(const char *s, size_t len, uint64_t *out)
{
	uint64_t v = 0;

	if (len == 0 || len > 19)
		return -EINVAL;
	for (size_t i = 0; i < len; i++) {
		if (s[i] < '0' || s[i] > '9')
			return -EINVAL;
		v = v * 10 + (uint64_t)(s[i] - '0');
	}
	*out = v;
	return 0;
}

/* Days from 1970-01-01 to y-m-d of the proleptic Gregorian calendar (H. Hinnant's
 * days_from_civil). */
static int64_t days_from_civil(int64_t y, int64_t m, int64_t d)
{
	y -= m <= 2;
	const int64_t era = (y >= 0 ? y : y - 399) / 400;
	const int64_t yoe = y - era * 400;
	const int64_t doy = (153 * (m + (m > 2 ? -3 : 9)) + 2) / 5 + d - 1;
	const int64_t doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;

	return era * 146097 + doe - 719468;
}

static bool leap(int64_t y)
{
	return (y % 4 == 0 && y % 100 != 0) || y % 400 == 0;
}

/* A fixed-width field of digits at s[at .. at + n). */
static bool field(const char *s, size_t len, size_t at, size_t n, int64_t *out)
{
	uint64_t v;

	if (at + n > len || digits(s + at, n, &v) < 0)
		return false;
	*out = (int64_t)v;
	return true;
}

/* YYYY-MM-DDTHH:MM[:SS[.f...]][Z] into ms; 0 or -EINVAL. */
static int iso_time(const char *s, int64_t *out)
{
	static const int mdays[12] = { 31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31 };
	const size_t len = strlen(s);
	int64_t y, mo, d, h, mi, sec = 0, ms = 0;
	size_t at = 16;

	if (!field(s, len, 0, 4, &y) || s[4] != '-' || !field(s, len, 5, 2, &mo) || s[7] != '-' ||
	    !field(s, len, 8, 2, &d) || (s[10] != 'T' && s[10] != 't' && s[10] != ' ') ||
	    !field(s, len, 11, 2, &h) || s[13] != ':' || !field(s, len, 14, 2, &mi))
		return -EINVAL;
	if (at < len && s[at] == ':') {
		if (!field(s, len, at + 1, 2, &sec))
			return -EINVAL;
		at += 3;
		if (at < len && s[at] == '.') {
			int64_t scale = 100;
			size_t k = at + 1;

			for (; k < len && s[k] >= '0' && s[k] <= '9'; k++) {
				ms += (s[k] - '0') * scale;
				scale /= 10;
			}
			if (k == at + 1 || k - at - 1 > 9)
				return -EINVAL;
			at = k;
		}
	}
	if (at < len && (s[at] == 'Z' || s[at] == 'z'))
		at++;
	if (at != len)
		return -EINVAL;
	if (mo < 1 || mo > 12 || d < 1 || h > 23 || mi > 59 || sec > 59 ||
	    d > mdays[mo - 1] + (mo == 2 && leap(y)))
		return -EINVAL;
	*out = ((days_from_civil(y, mo, d) * 24 + h) * 60 + mi) * 60000 + sec * 1000 + ms;
	return 0;
}

int gw_webreq_time(const struct gw_webreq *r, const char *name, int64_t now_ms, int64_t dflt,
		   int64_t *out_ms, struct gw_webreq_err *e)
{
	const char *v = gw_webreq_get(r, name);
	const size_t len = v ? strlen(v) : 0;
	uint64_t n;
	int64_t t;

	if (!v) {
		*out_ms = dflt;
		return 0;
	}
	if (strcmp(v, "now") == 0) {
		t = now_ms;
	} else if (v[0] == '-' || strncmp(v, "now-", 4) == 0) {
		static const struct { char unit; int64_t ms; } units[] = {
			{ 's', 1000 }, { 'm', 60000 }, { 'h', 3600000 }, { 'd', 86400000 },
			{ 'w', 7 * 86400000LL }, { 'y', 365 * 86400000LL },
		};
		const size_t skip = v[0] == '-' ? 1 : 4;
		int64_t unit = 0;

		for (size_t i = 0; len > skip && i < sizeof units / sizeof units[0]; i++)
			if (v[len - 1] == units[i].unit)
				unit = units[i].ms;
		/* at most 10000 years back: no overflow, and nothing older exists */
		if (!unit || digits(v + skip, len - skip - 1, &n) < 0 ||
		    n > (uint64_t)(TIME_MAX_MS / unit))
			return refuse(e, name, "parameter '%s': '%s'; %s", name, v, time_expected);
		t = now_ms - (int64_t)n * unit;
	} else if (digits(v, len, &n) == 0) {
		if (n > (uint64_t)TIME_MAX_MS)
			return refuse(e, name, "parameter '%s': %s is after year 9999; %s", name, v,
				      time_expected);
		t = (int64_t)n;
	} else if (iso_time(v, &t) < 0) {
		return refuse(e, name, "parameter '%s': '%s'; %s", name, v, time_expected);
	}
	if (t < 0)
		t = 0;
	*out_ms = t;
	return 0;
}

int gw_webreq_uint(const struct gw_webreq *r, const char *name, uint64_t min, uint64_t max,
		   uint64_t dflt, uint64_t *out, struct gw_webreq_err *e)
{
	const char *v = gw_webreq_get(r, name);
	uint64_t n;

	if (!v) {
		*out = dflt;
		return 0;
	}
	if (digits(v, strlen(v), &n) < 0 || n < min || n > max)
		return refuse(e, name, "parameter '%s': '%s'; expected an integer from %llu to %llu",
			      name, v, (unsigned long long)min, (unsigned long long)max);
	*out = n;
	return 0;
}

bool gw_webreq_name_ok(const char *s, size_t max_len)
{
	const size_t len = strlen(s);

	if (len == 0 || len > max_len || s[0] == '.')
		return false;
	for (size_t i = 0; i < len; i++) {
		const char c = s[i];

		if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
		      c == '_' || c == '.' || c == '-'))
			return false;
	}
	return true;
}

int gw_webreq_name(const struct gw_webreq *r, const char *name, const char *dflt, char *out,
		   size_t size, struct gw_webreq_err *e)
{
	const char *v = gw_webreq_get(r, name);

	if (!v && !dflt) {
		refuse(e, name, "parameter '%s' is required", name);
		return -ENOENT;
	}
	if (!v) {
		snprintf(out, size, "%s", dflt);
		return 0;
	}
	if (!gw_webreq_name_ok(v, size - 1))
		return refuse(e, name, "parameter '%s': '%.64s'; expected 1-%zu of A-Z, a-z, 0-9, "
			      "'_', '.', '-' (not starting with '.')", name, v, size - 1);
	snprintf(out, size, "%s", v);
	return 0;
}

int gw_webreq_asset_path(const char *path, char *out, size_t size)
{
	size_t segs = 0, o = 0;

	if (strcmp(path, "/") == 0)
		path = "/index.html";
	if (path[0] != '/')
		return -EINVAL;
	for (const char *s = path + 1;;) {
		const char *end = strchr(s, '/');
		const size_t n = end ? (size_t)(end - s) : strlen(s);

		if (n == 0 || n > 64 || s[0] == '.' || ++segs > 8)
			return -EINVAL;
		for (size_t i = 0; i < n; i++) {
			const char c = s[i];

			if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') ||
			      (c >= '0' && c <= '9') || c == '_' || c == '.' || c == '-'))
				return -EINVAL;
		}
		if (o + (o ? 1 : 0) + n + 1 > size)
			return -EINVAL;
		if (o)
			out[o++] = '/';
		memcpy(out + o, s, n);
		o += n;
		out[o] = '\0';
		if (!end)
			return 0;
		s = end + 1;
	}
}

bool gw_webreq_capture_name_ok(const char *name)
{
	/* capture-YYYYMMDDTHHMMSSZ-N.wav|.json */
	static const char pattern[] = "capture-DDDDDDDDTDDDDDDZ-";
	const size_t plen = sizeof pattern - 1, len = strlen(name);
	size_t i = plen, digits_n = 0;

	if (len <= plen)
		return false;
	for (size_t k = 0; k < plen; k++) {
		const char c = name[k];

		if (pattern[k] == 'D' ? c < '0' || c > '9' : c != pattern[k])
			return false;
	}
	for (; i < len && name[i] >= '0' && name[i] <= '9'; i++)
		digits_n++;
	if (digits_n == 0 || digits_n > 10)
		return false;
	return strcmp(name + i, ".wav") == 0 || strcmp(name + i, ".json") == 0;
}

bool gw_webreq_bearer_ok(const char *header, const char *token, size_t len)
{
	static const char scheme[] = "Bearer ";
	const size_t slen = sizeof scheme - 1;
	size_t hlen;
	unsigned char diff;

	if (!header || !token || len == 0)
		return false;
	hlen = strlen(header);
	if (hlen < slen || strncmp(header, scheme, slen) != 0)
		return false;
	header += slen;
	hlen -= slen;
	/* every byte of the header is compared (with the token's, cycled), and the length too:
	 * the time depends on the header's length only */
	diff = hlen != len;
	for (size_t i = 0; i < hlen; i++)
		diff |= (unsigned char)(header[i] ^ token[i % len]);
	return diff == 0;
}

int gw_webreq_listen_parse(const char *s, char *host, size_t host_size, unsigned *port,
			   bool *ipv6, struct gw_webreq_err *e)
{
	static const char expected[] = "expected HOST:PORT, [IPV6]:PORT or :PORT with a port from "
				       "1 to 65535 (127.0.0.1:8790, [::1]:8790)";
	const char *colon, *h = s;
	size_t hlen;
	uint64_t p;

	*ipv6 = false;
	if (s[0] == '[') {
		const char *close = strchr(s, ']');

		if (!close || close[1] != ':')
			return refuse(e, "listen", "'%.64s': %s", s, expected);
		h = s + 1;
		hlen = (size_t)(close - h);
		colon = close + 1;
		*ipv6 = true;
	} else {
		colon = strrchr(s, ':');
		if (!colon || memchr(s, ':', (size_t)(colon - s)))
			return refuse(e, "listen", "'%.64s': %s", s, expected);
		hlen = (size_t)(colon - s);
	}
	if (digits(colon + 1, strlen(colon + 1), &p) < 0 || p < 1 || p > 65535)
		return refuse(e, "listen", "'%.64s': %s", s, expected);
	if ((*ipv6 && hlen == 0) || hlen + 1 > host_size || hlen > 253)
		return refuse(e, "listen", "'%.64s': %s", s, expected);
	for (size_t i = 0; i < hlen; i++) {
		const char c = h[i];
		const bool ok = (c >= '0' && c <= '9') || (c >= 'a' && c <= 'z') ||
				(c >= 'A' && c <= 'Z') || c == '.' || c == '-' ||
				(*ipv6 && (c == ':' || c == '%'));

		if (!ok)
			return refuse(e, "listen", "'%.64s': %s", s, expected);
	}
	if (hlen == 0)
		snprintf(host, host_size, "0.0.0.0");
	else
		snprintf(host, host_size, "%.*s", (int)hlen, h);
	*port = (unsigned)p;
	return 0;
}

bool gw_webreq_host_is_loopback(const char *host)
{
	return strncmp(host, "127.", 4) == 0 || strcmp(host, "::1") == 0 ||
	       strcmp(host, "localhost") == 0;
}
