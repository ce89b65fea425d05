#!/bin/bash
NEW=${NEW:-target/release/sph2d}
mkdir -p /tmp/memrun
for n in 100000 1000000; do
 for args in "--backend seq" "--backend rayon --workers 2" "--backend actix --workers 2" "--backend actix --workers 2 --snapshot copy" "--backend channels --workers 2" "--backend channels --workers 2 --snapshot copy" "--backend channels-domains --workers 2" "--backend actix-domains --workers 2"; do
    rm -rf /tmp/memout2
    /usr/bin/time -o /tmp/memrun/kib2 -f %M $NEW run -q --particles $n --steps 30 $args --out /tmp/memout2 >/dev/null 2>/tmp/memrun/err2 || { echo "$n $args failed: $(cat /tmp/memrun/err2)"; continue; }
    kib=$(tail -1 /tmp/memrun/kib2)
    echo "$n ${args#--backend }: $kib KiB = $(python3 -c "print(round($kib/1024,1))") MiB"
 done
done
