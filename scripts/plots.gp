# scripts/plots.gp - the benchmark plots from `rad bench --out DIR` data files:
#   gnuplot -e "dir='build/bench'" scripts/plots.gp
# bench-time.png (paper Fig. 5), bench-memory.png (Fig. 6), bench-pareto-N.png (error vs time).
if (!exists("dir")) dir = "build/bench"
set terminal pngcairo size 960,640 font "sans,11" noenhanced
set datafile missing "nan"
set grid
set key left top box opaque

# ---- Fig. 5: time of one relight vs patches
set output dir."/bench-time.png"
set title "Relight time vs patch count: Cornell box, CPU backend (median of repeated runs)"
set xlabel "patches n"
set ylabel "ms per relight (log scale)"
set logscale y
set xrange [*:*]
plot for [i=2:*] dir."/fig5.dat" using 1:i with linespoints lw 2 pt 7 title columnheader(i)
unset logscale y

# ---- Fig. 6: matrix memory vs patches
set output dir."/bench-memory.png"
set title "Matrix memory vs patch count (bytes held, MB)"
set ylabel "MB"
plot for [i=2:*] dir."/fig6.dat" using 1:i with linespoints lw 2 pt 7 title columnheader(i)

# ---- error vs time, every setting: the Pareto front (left), the BC1 settings close up (right)
load dir."/plots.inc"
set terminal pngcairo size 1400,620 font "sans,11" noenhanced
do for [k=1:words(pareto_targets)] {
    t = word(pareto_targets, k)
    nn = word(pareto_ns, k)
    set output dir."/bench-pareto-".t.".png"
    set multiplot layout 1,2 title "Error vs time, every setting: Cornell box n = ".nn.", CPU backend"
    set logscale xy
    set format y "%.0e"
    set format x "%g"
    set xlabel "ms per relight (log scale)"
    set ylabel "relative RMS error vs exact solve (log scale)"
    set key right top box opaque
    set title "all variants"
    plot dir."/pareto-".t.".dat" index 0 using 1:2 with points pt 7 ps 1.6 lc rgb "#d62728" title "naive, k bounces", \
         "" index 0 using 1:2:3 with labels offset 0,1 font ",9" notitle, \
         "" index 1 using 1:2 with points pt 5 ps 1.6 lc rgb "#1f77b4" title "float RGB S", \
         "" index 2 using 1:2 with points pt 9 ps 1.4 lc rgb "#2ca02c" title "BC1 S (settings)", \
         dir."/front-".t.".dat" using 1:2 with linespoints dt 2 lw 2 pt 6 ps 2.2 lc rgb "black" title "Pareto front"
    unset logscale x
    set format x "%.2f"
    set xlabel "ms per relight"
    set title "BC1 settings (one change from the default each)"
    set key left top
    plot dir."/pareto-".t.".dat" index 2 using 1:2 with points pt 9 ps 1.6 lc rgb "#2ca02c" title "BC1 S", \
         "" index 2 using 1:2:3 with labels left offset 1,0 font ",9" notitle
    unset multiplot
}
