/* Error messages of the library: a caller's buffer of GW_ERR_MAX bytes that a failing function
 * fills with one line, "FILE:LINE: what was expected" or "FILE: what went wrong" (systemd's
 * rule: the library returns a negative errno and never prints; the caller prints once). */
#ifndef GW_BASE_ERR_H
#define GW_BASE_ERR_H

#define GW_ERR_MAX 512

/* snprintf into err (GW_ERR_MAX bytes): a long message is cut, never overflows, and the
 * compiler's truncation warning for snprintf into a fixed buffer does not apply. */
void gw_errf(char *err, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

#endif
