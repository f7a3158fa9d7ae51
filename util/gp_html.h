/*
 * gp_html.h: HTML text escaping, shared by `granpipe report` (src/cli) and the report stage
 * (stages/report). No granpipe dependencies: stages may link it (static library gp_html).
 */
#ifndef GP_HTML_H
#define GP_HTML_H

#include <stdio.h>

/* Write text to out with <, >, & and " as entities, fit for element content and for a
 * double-quoted attribute value. NULL writes nothing. Borrows both; thread-safe (stdio locking
 * per character). */
void gp_html_escape(FILE *out, const char *text);

#endif /* GP_HTML_H */
