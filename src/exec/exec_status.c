/* exec_status.c: names and texts of the ABI status codes (generated from GP_STATUS_MAP). */
#include "exec_task.h"

#include <string.h>

const char *gp_exec_status_name(int status)
{
    switch (status) {
#define GP_NAME_CASE_(name, value, text)                                                           \
    case value:                                                                                    \
        return #name;
        GP_STATUS_MAP(GP_NAME_CASE_)
#undef GP_NAME_CASE_
    }
    return "UNKNOWN";
}

const char *gp_exec_status_text(int status)
{
    switch (status) {
#define GP_TEXT_CASE_(name, value, text)                                                           \
    case value:                                                                                    \
        return text;
        GP_STATUS_MAP(GP_TEXT_CASE_)
#undef GP_TEXT_CASE_
    }
    return "unknown status";
}

int gp_exec_status_parse(const char *name)
{
#define GP_PARSE_CASE_(sym, value, text)                                                           \
    if (strcmp(name, #sym) == 0) return value;
    GP_STATUS_MAP(GP_PARSE_CASE_)
#undef GP_PARSE_CASE_
    return GP_EINTERNAL;
}
