/* version.h - shigusa's version, for --version and the API description. */
#ifndef SHG_VERSION_H
#define SHG_VERSION_H

#define SHG_VERSION "0.1.0"

#endif
