import csv,statistics,glob,sys
d={}
for f in glob.glob('*.csv'):
    b,n,i=f[:-4].split('-')
    for r in csv.DictReader(open(f)):
        d.setdefault((r['backend'],int(r['particles'])),{}).setdefault(b,{})[int(i)]=(float(r['steps_per_s_median']),float(r['overhead_us']))
print(f"{'backend':17}{'particles':>9}{'old median':>11}{'new median':>11}{'new/old':>8}{'pairs: median (min-max)':>26}{'ovh old/new us':>16}")
for (be,n),v in sorted(d.items(), key=lambda x:(x[0][1],x[0][0])):
    o=[v['old'][i][0] for i in sorted(v['old'])]; nw=[v['new'][i][0] for i in sorted(v['new'])]
    pr=[nw[i]/o[i] for i in range(len(o))]
    oo=statistics.median(v['old'][i][1] for i in v['old']); no=statistics.median(v['new'][i][1] for i in v['new'])
    print(f"{be:17}{n:>9}{statistics.median(o):>11.1f}{statistics.median(nw):>11.1f}{statistics.median(nw)/statistics.median(o):>8.3f}{statistics.median(pr):>10.3f} ({min(pr):.2f}-{max(pr):.2f}){oo:>9.1f}/{no:.1f}")
