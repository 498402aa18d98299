/* Words of messages: the list of names an "unknown name" message offers (so
 * that a mistyped --subdiv or --var says what would have been accepted),
 * and counted nouns ("1 face", "2 faces").  Both are part of the public
 * core header (pb_name_list, pb_plural), since the command's messages use
 * them too; this header names them for the rooms. */
#ifndef PB_CORE_NAMES_H
#define PB_CORE_NAMES_H

#include "paintbake/core.h"

#endif
