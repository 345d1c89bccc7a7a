/*
 * viewer.h - GET /: a self-contained web page that asks the daemon for a
 * label sequence's angles and animates the hand: the skeleton in
 * perspective, spheres at joints and tips (the paper's Fig. 1), forward
 * kinematics in the page with the skeleton of core/hand.c embedded.
 */
#ifndef SHG_VIEWER_H
#define SHG_VIEWER_H

#include "dbuf.h"

/* The page, with the skeleton's offsets filled in. */
int shg_viewer_page(shg_dbuf *out);

#endif
