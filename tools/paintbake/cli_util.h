/* Helpers every `paintbake` subcommand shares, one header per job: the
 * argument scanner (cli_args.h), the library calls made alike by every
 * command (cli_library.h) and text output (cli_text.h).  Only the tools
 * print or exit; these helpers never exit, they return the exit code for the
 * command to return. */
#ifndef CLI_UTIL_H
#define CLI_UTIL_H

#include "cli_args.h"
#include "cli_library.h"
#include "cli_text.h"

#endif
