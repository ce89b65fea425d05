#!/bin/bash
# Peak RSS of one run per configuration, the build before (old) and this one (new) alternating.
mkdir -p /tmp/memrun
OLD=${OLD:-/tmp/oldtarget/release/sph2d}; NEW=${NEW:-target/release/sph2d}
while read -r n args; do
  for b in old new; do
    bin=$OLD; [ $b = new ] && bin=$NEW
    rm -rf /tmp/memout
    /usr/bin/time -o /tmp/memrun/kib -f %M $bin run -q --particles $n --steps 30 $args --out /tmp/memout >/dev/null 2>/tmp/memrun/err || { echo "$b $n $args failed: $(cat /tmp/memrun/err)"; continue; }
    kib=$(tail -1 /tmp/memrun/kib)
    count=$(python3 -c "import json;print(json.load(open('/tmp/memout/run.json'))['fluid_particles'])" 2>/dev/null)
    echo "$b $n $args: $kib KiB = $(python3 -c "print(round($kib/1024,1))") MiB, $(python3 -c "print(round($kib*1024/$count))") B per particle ($count fluid particles)"
  done
done <<'LIST'
1000000 --backend seq
1000000 --backend channels-domains --workers 2
1000000 --backend actix-domains --workers 2
1000000 --backend channels --workers 2
1000000 --backend actix --workers 2 --snapshot copy
1000000 --backend seq --solver dfsph
1000000 --backend channels-domains --workers 2 --solver dfsph
1000000 --backend channels-domains --workers 2 --density-diffusion antuono
100000 --backend seq
100000 --backend channels-domains --workers 2
LIST
