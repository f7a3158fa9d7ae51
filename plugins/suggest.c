/*
 * suggest.c: nearest-name suggestions ("did you mean 'R_d'?") by Levenshtein distance.
 */
#include "gp_plugins.h"

#include <ctype.h>
#include <stdlib.h>
#include <string.h>

size_t gp_plugins_edit_distance(const char *a, const char *b)
{
    size_t la = strlen(a), lb = strlen(b);
    size_t small[64];
    size_t *row = lb + 1 <= 64 ? small : malloc((lb + 1) * sizeof *row);
    if (!row) return (size_t)-1;
    for (size_t j = 0; j <= lb; j++) row[j] = j;
    for (size_t i = 1; i <= la; i++) {
        size_t diag = row[0];
        row[0] = i;
        for (size_t j = 1; j <= lb; j++) {
            size_t up = row[j];
            size_t cost = a[i - 1] == b[j - 1] ? 0 : 1;
            size_t best = diag + cost;
            if (row[j] + 1 < best) best = row[j] + 1;
            if (row[j - 1] + 1 < best) best = row[j - 1] + 1;
            row[j] = best;
            diag = up;
        }
    }
    size_t d = row[lb];
    if (row != small) free(row);
    return d;
}

static int same_ignoring_case(const char *a, const char *b)
{
    for (; *a && *b; a++, b++)
        if (tolower((unsigned char)*a) != tolower((unsigned char)*b)) return 0;
    return *a == *b;
}

const char *gp_plugins_nearest(const char *word, const char *const *cands, size_t n)
{
    const char *best = NULL;
    size_t best_d = (size_t)-1;
    size_t lw = strlen(word);
    for (size_t i = 0; i < n; i++) {
        if (!cands[i]) continue;
        if (same_ignoring_case(word, cands[i])) return cands[i];
        size_t d = gp_plugins_edit_distance(word, cands[i]);
        size_t lc = strlen(cands[i]);
        size_t limit = (lw > lc ? lw : lc) / 3;
        if (limit < 2) limit = lw <= 2 ? 1 : 2;
        if (d <= limit && d < best_d) {
            best_d = d;
            best = cands[i];
        }
    }
    return best;
}
