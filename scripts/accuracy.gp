# accuracy.gp - docs/accuracy_error.png from $OUT/accuracy.tsv (scripts/accuracy.sh exports
# OUT). Relative RMS of the full image (Cornell box, Sibenik, conference room, Sponza) against the path-traced reference with the reference's
# noise taken out (emitter pixels masked), vs patch count and vs relight time (fastest of 21
# S multiplies, CPU backend).
out = system("echo ${OUT:-/tmp/rad-accuracy}")
sel(s, c, f) = sprintf("< awk -F'\t' '$1==\"%s\" && $2==\"%s\" && $3==\"%s\"' %s/accuracy.tsv", s, c, f, out)
set terminal pngcairo size 960,400 font ",10"
set output "docs/accuracy_error.png"
set datafile separator "\t"
set multiplot layout 1,2
set logscale xy
set grid
set key top right font ",8"
set ylabel "relative RMS vs reference (noise removed)"
set xlabel "patches"
set title "error vs patch count"
plot sel("cornell","on","float") using 5:11 w lp pt 7 lc 1 t "Cornell, float S", \
     sel("cornell","on","bc1") using 5:11 w lp pt 6 lc 1 dt 2 t "Cornell, BC1", \
     sel("cornell","off","float") using 5:11 w lp pt 5 lc 2 t "Cornell, float S, --no-cull --no-balance", \
     sel("sibenik","on","float") using 5:11 w lp pt 9 lc 3 t "Sibenik, float S", \
     sel("sibenik","on","bc1") using 5:11 w lp pt 8 lc 3 dt 2 t "Sibenik, BC1", \
     sel("sibenik","nobal","float") using 5:11 w lp pt 13 lc 4 t "Sibenik, float S, --no-balance", \
     sel("conference","on","float") using 5:11 w lp pt 11 lc 5 t "conference, float S", \
     sel("sponza","on","float") using 5:11 w lp pt 15 lc 6 t "Sponza, float S"
set xlabel "relight time (S multiply, CPU backend), ms"
set title "error vs relight time"
plot sel("cornell","on","float") using 9:11 w lp pt 7 lc 1 t "Cornell, float S", \
     sel("cornell","on","bc1") using 9:11 w lp pt 6 lc 1 dt 2 t "Cornell, BC1", \
     sel("sibenik","on","float") using 9:11 w lp pt 9 lc 3 t "Sibenik, float S", \
     sel("sibenik","on","bc1") using 9:11 w lp pt 8 lc 3 dt 2 t "Sibenik, BC1", \
     sel("conference","on","float") using 9:11 w lp pt 11 lc 5 t "conference, float S", \
     sel("sponza","on","float") using 9:11 w lp pt 15 lc 6 t "Sponza, float S"
unset multiplot
