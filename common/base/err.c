#include "err.h"

#include <stdarg.h>
#include <stdio.h>

void gw_errf(char *err, const char *fmt, ...)
{
	va_list ap;

	va_start(ap, fmt);
	vsnprintf(err, GW_ERR_MAX, fmt, ap);
	va_end(ap);
}
