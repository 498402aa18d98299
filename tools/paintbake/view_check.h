/* The blind-view check of `paintbake views`, `eval` and `bake`
 * (view_check.c). */
#ifndef CLI_VIEW_CHECK_H
#define CLI_VIEW_CHECK_H

struct pb_scene;

/* Prints, on standard error, one line per view of the asset that sees no
 * quad of any subdiv receiving paint (pb_live_views_seen), naming the view
 * and its pose: a warning, or with `strict` an error.  Returns how many
 * (0 also when the check itself could not run: it is printed as a warning
 * and does not stop the command). */
int cli_warn_blind_views(const char *scene_path, const struct pb_scene *scene, int strict);

#endif
