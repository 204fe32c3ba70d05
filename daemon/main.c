/* gearwatchd: the condition-monitoring service. */
#include <stdio.h>
#include <string.h>

#include "config.h"

int main(int argc, char **argv)
{
	(void)argc;
	(void)argv;
	fprintf(stderr, "gearwatchd: not built yet\n");
	return 1;
}
