/* Error messages of the library: a caller's buffer of GW_ERR_MAX bytes that a failing function
 * fills with one line, "FILE:LINE: what was expected" or "FILE: what went wrong" (systemd's
 * rule: the library returns a negative errno and never prints; the caller prints once). */
#ifndef GW_BASE_ERR_H
#define GW_BASE_ERR_H

#define GW_ERR_MAX 512

/* snprintf into err (GW_ERR_MAX bytes): a long message is cut, never overflows, and the
 * compiler's truncation warning for snprintf into a fixed buffer does not apply. */
void gw_errf(char *err, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* The verdict of a module's check of its own settings (the section of the configuration it
 * owns): what is wrong, and the keys that make it so, so that the configuration can name the
 * line where the last of them was set. A module never knows files or lines. */
#define GW_CHECK_KEYS 5
struct gw_check {
	const char *key[GW_CHECK_KEYS + 1];   /* key names, NULL-terminated */
	char what[GW_ERR_MAX];                /* "planets cannot be ...": no file, no section */
};

/* Fill c with keys (a NULL-terminated list of at most GW_CHECK_KEYS) and the message;
 * returns -EINVAL, for `return gw_check_fail(...)`. */
int gw_check_fail(struct gw_check *c, const char *const *keys, const char *fmt, ...)
	__attribute__((format(printf, 3, 4)));

#endif
