/* gp_html.c: HTML text escaping (gp_html.h). */
#include "gp_html.h"

void gp_html_escape(FILE *out, const char *text)
{
    for (const char *t = text; t && *t; t++) {
        if (*t == '<')
            fputs("&lt;", out);
        else if (*t == '>')
            fputs("&gt;", out);
        else if (*t == '&')
            fputs("&amp;", out);
        else if (*t == '"')
            fputs("&quot;", out);
        else
            fputc(*t, out);
    }
}
