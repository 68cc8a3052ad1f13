import json, glob, sys
for f in sorted(glob.glob(sys.argv[1] + "/result.json")):
    d = json.load(open(f))
    for k, m in d['metrics']['methods'].items():
        g = lambda kk: m[kk]
        print(f.split('/')[2], "door before", g('source_before')['success_rate'], round(g('source_before')['mean_return'], 1),
              "| hammer", g('target_after')['success_rate'], round(g('target_after')['mean_return'], 1), round(g('target_after')['std_return'], 1),
              "| door after", g('source_after')['success_rate'], "| det", g('deterioration_pp'), "|", round(d['wall_time_s']), "s")
