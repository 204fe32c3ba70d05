/* The requests `gearwatch web` accepts, parsed without I/O (pure functions, fuzzed by
 * tests/fuzz/fuzz_webreq.c): the request target as the client sent it (path and query string,
 * percent-encoded), the typed query parameters of the API, the path of a static asset, the
 * bearer token of an acknowledge, and the [web] listen address.
 *
 * Every refusal says which parameter is wrong and what was expected, for a 400 answer:
 *   GET /api/trend?feature=ring_a.rms&from=yesterday
 *   -> param "from", "expected milliseconds since 1970, an ISO 8601 UTC time
 *      (2026-05-01T12:00:00Z), now or a time before now (-1h, -7d)"
 * Decoding: %XX with two hex digits ('+' is a blank in the query only); a malformed escape,
 * an escaped or raw NUL or control character, or a decoded path segment "." or ".." is
 * refused, never passed on. */
#ifndef GW_NET_WEBREQ_H
#define GW_NET_WEBREQ_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#define GW_WEBREQ_TARGET_MAX 2048    /* longest request target accepted */
#define GW_WEBREQ_PATH_MAX 256
#define GW_WEBREQ_NAME_MAX 32
#define GW_WEBREQ_VALUE_MAX 256
#define GW_WEBREQ_PARAMS_MAX 16
#define GW_WEBREQ_MSG_MAX 256

struct gw_webreq_param {
	char name[GW_WEBREQ_NAME_MAX];
	char value[GW_WEBREQ_VALUE_MAX];
};

struct gw_webreq {
	char path[GW_WEBREQ_PATH_MAX];          /* decoded, starts with '/' */
	size_t n;
	struct gw_webreq_param p[GW_WEBREQ_PARAMS_MAX];
};

/* Why a request was refused: the parameter ("" for the path itself) and the message. */
struct gw_webreq_err {
	char param[GW_WEBREQ_NAME_MAX];
	char msg[GW_WEBREQ_MSG_MAX];
};

/* Decode len bytes of in into out (size bytes, NUL-terminated). Returns the decoded length,
 * -EINVAL for a bad escape or a NUL or control character (raw or escaped), -E2BIG when it does
 * not fit. plus_is_space: '+' decodes to ' ' (a query string). */
int gw_webreq_unescape(const char *in, size_t len, bool plus_is_space, char *out, size_t size);

/* Split a request target ("/api/trend?feature=ring_a.rms&points=500", len bytes, not
 * NUL-terminated) into r: the decoded path and the parameters. Refused (-EINVAL with e): no
 * leading '/', longer than GW_WEBREQ_TARGET_MAX, a path of a '\\', an empty, "." or ".."
 * segment, or a bad escape; a parameter whose name is not 1-31 of [a-z0-9_], given twice, with
 * a value too long or badly escaped, or more than GW_WEBREQ_PARAMS_MAX of them. A '#'
 * fragment is dropped. */
int gw_webreq_parse(const char *target, size_t len, struct gw_webreq *r, struct gw_webreq_err *e);

/* The value of parameter name, or NULL when absent. */
const char *gw_webreq_get(const struct gw_webreq *r, const char *name);

/* Only the parameters of names (NULL-terminated): 0, or -EINVAL naming the first other one
 * and the ones expected. */
int gw_webreq_only(const struct gw_webreq *r, const char *const *names, struct gw_webreq_err *e);

/* A time parameter into *out_ms (ms since 1970, UTC): an integer of milliseconds (0 to
 * 253402300799999, the end of year 9999), an ISO 8601 UTC time YYYY-MM-DDTHH:MM[:SS[.fff]]Z
 * (or without the Z), "now", or a span before now "-N" + s|m|h|d|w|y (365 d), e.g. "-1h",
 * "-30d". Absent: dflt. -EINVAL with e otherwise. */
int gw_webreq_time(const struct gw_webreq *r, const char *name, int64_t now_ms, int64_t dflt,
		   int64_t *out_ms, struct gw_webreq_err *e);

/* An integer parameter in [min, max], decimal digits only; absent: dflt. */
int gw_webreq_uint(const struct gw_webreq *r, const char *name, uint64_t min, uint64_t max,
		   uint64_t dflt, uint64_t *out, struct gw_webreq_err *e);

/* A name parameter (a feature "ring_a.env.planet1", a machine, a sensor): 1 to size - 1
 * characters of [A-Za-z0-9_.-] not starting with '.'. Absent: dflt copied (NULL: -ENOENT with
 * e saying the parameter is required). */
int gw_webreq_name(const struct gw_webreq *r, const char *name, const char *dflt, char *out,
		   size_t size, struct gw_webreq_err *e);

/* Whether s is such a name. */
bool gw_webreq_name_ok(const char *s, size_t max_len);

/* The file a decoded path names below an asset directory: "/" and "/index.html" give
 * "index.html", "/js/dygraph.min.js" gives "js/dygraph.min.js". Each segment 1-64 of
 * [A-Za-z0-9._-], not starting with '.', at most 8 segments, no empty segment or trailing '/'
 * (but "/"). 0, or -EINVAL: the path names nothing that may be served. */
int gw_webreq_asset_path(const char *path, char *out, size_t size);

/* Whether a capture's file name is one the daemon writes (daemon/capture.c):
 * "capture-YYYYMMDDTHHMMSSZ-N.wav" or its ".json" sidecar; nothing else is listed or served. */
bool gw_webreq_capture_name_ok(const char *name);

/* Whether an Authorization header value is "Bearer TOKEN" with TOKEN equal to token (len
 * bytes), compared in time that depends only on the header's length, not on where the first
 * difference is. NULL header or len 0: false. */
bool gw_webreq_bearer_ok(const char *header, const char *token, size_t len);

/* A listen address "HOST:PORT", "[IPV6]:PORT" or ":PORT" (all IPv4 interfaces): the host
 * ("0.0.0.0" for ":PORT"; IPv6 without brackets) into host, port 1-65535. Only the syntax is
 * checked (the host is a numeric address or a name); 0 or -EINVAL with e->msg. */
int gw_webreq_listen_parse(const char *s, char *host, size_t host_size, unsigned *port,
			   bool *ipv6, struct gw_webreq_err *e);

/* Whether a host of gw_webreq_listen_parse is this computer only: 127.0.0.0/8, ::1,
 * localhost. */
bool gw_webreq_host_is_loopback(const char *host);

#endif
