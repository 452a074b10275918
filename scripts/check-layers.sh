#!/usr/bin/env bash
# Part of the build: every system header a layer includes is one its layer
# may use (the compiler finds every header of /usr/include, whatever the
# layer's -I flags, so these lists hold the line the flags cannot). The
# project's own headers are held by the include paths (see the Makefile).
#   engine: libc, libm, POSIX basics, cJSON
#   render: the engine's, OpenGL/OSMesa, cairo, libdeflate (PNG), libav for video,
#           FreeType (render/font.c loads the font file)
#   server: the engine's, libmicrohttpd, sockets and the POSIX system calls, glibc's malloc.h (its trim threshold),
#           its stores' clients (SQLite, libpq)
#   cli:    the engine's, getopt and the POSIX system calls
set -uo pipefail
cd "$(dirname "$0")/.."
libc='assert|complex|ctype|errno|fenv|float|inttypes|iso646|limits|locale|math|setjmp|signal|stdalign|stdarg|stdatomic|stdbool|stddef|stdint|stdio|stdlib|stdnoreturn|string|strings|tgmath|time|uchar|wchar|wctype|unistd|fcntl|pthread|sys/types|sys/stat|sys/time|sys/random'
engine="($libc|cJSON)\.h"
render="($libc|cJSON|libdeflate|cairo(-pdf|-svg|-ft)?|ft2build|GL/(gl|glext|osmesa))\.h|(libavcodec|libavformat|libavutil|libswscale)/[a-z_]+\.h"
server="($libc|cJSON|microhttpd|getopt|malloc|poll|sqlite3|libpq-fe|sys/[a-z_]+|netinet/[a-z_]+|arpa/[a-z_]+)\.h"
cli="($libc|getopt|sys/[a-z_]+)\.h"
bad=0
check() { # layer, pattern
  local f inc
  for f in "$1"/*.[ch]; do
    [ -f "$f" ] || continue
    while IFS= read -r inc; do
      if ! printf '%s\n' "$inc" | grep -qxE "$2"; then
        echo "$f: includes <$inc>, which the $1 layer may not use (scripts/check-layers.sh)"
        bad=1
      fi
    done < <(sed -n 's/^[[:space:]]*#[[:space:]]*include[[:space:]]*<\([^>]*\)>.*/\1/p' "$f")
  done
}
check engine "$engine"
check render "$render"
check server "$server"
check cli "$cli"
exit $bad
