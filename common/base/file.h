/* Whether a file can be read, and if not why, in the words a user expects ("no such file",
 * "is a directory", "permission denied"), the same in every message that names a file the
 * daemon or a command cannot read. */
#ifndef GW_BASE_FILE_H
#define GW_BASE_FILE_H

/* 0 when path opens for reading and is no directory, else a negative errno (-EISDIR for a
 * directory). A FIFO is not waited on. */
int gw_file_readable(const char *path);

/* The words for gw_file_readable's refusal e (static text). */
const char *gw_file_error(int e);

#endif
