#include "err.h"

#include <errno.h>
#include <stdarg.h>
#include <stdio.h>

int gw_check_fail(struct gw_check *c, const char *const *keys, const char *fmt, ...)
{
	va_list ap;
	size_t n = 0;

	while (keys && keys[n] && n < GW_CHECK_KEYS) {
		c->key[n] = keys[n];
		n++;
	}
	c->key[n] = NULL;
	va_start(ap, fmt);
	vsnprintf(c->what, sizeof c->what, fmt, ap);
	va_end(ap);
	return -EINVAL;
}

void gw_errf(char *err, const char *fmt, ...)
{
	va_list ap;

	va_start(ap, fmt);
	vsnprintf(err, GW_ERR_MAX, fmt, ap);
	va_end(ap);
}
