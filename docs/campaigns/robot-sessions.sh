#!/usr/bin/env bash
# Six robot sessions back to back on one server and one `kuka-sim --patient input`, played by
# `patient-bot` seeds 3-8 (targets 0.10:0.10, predictive balancer); one JSON line per session.
# SEEDS=9,10,11 picks other patient-bot seeds. Each session's clinician socket (every frame and board)
# is recorded to live<session id>.jsonl; docs/campaigns/where-the-patient-was.py DIR summarises them.
# Extra adapter options in KUKA_ARGS, e.g. the lab set-up (docs/kuka-sim.md):
#   KUKA_ARGS="--shoulder-pos=0.7,-0.55,0.35 --shoulder-yaw-deg=0 --mount-rpy-deg=0,0,0 --brace-mount=0,0,0,0,0" docs/campaigns/robot-sessions.sh
set -u
cd "$(dirname "$0")/../.."
CG=.venv/bin/cuffguard; PY=.venv/bin/python
tmp=$(mktemp -d); pids=""
# KEEP_LOGS=DIR keeps the server's, the adapter's and the bots' logs and the session database there.
trap 'for p in $pids; do kill $p 2>/dev/null; done; sleep 1; for p in $pids; do kill -9 $p 2>/dev/null; done; [ -n "${KEEP_LOGS:-}" ] && mkdir -p "$KEEP_LOGS" && cp -r $tmp/. "$KEEP_LOGS"/; rm -rf $tmp' EXIT
db=$tmp/live.db; ZP=17637; HP=18637
printf 'correct-horse-battery\n' | $CG users create c@clinic.test --role clinician --password-stdin --db $db >/dev/null 2>&1
$CG server --port $HP --listen tcp/127.0.0.1:$ZP --db $db >$tmp/server.log 2>&1 & pids="$pids $!"
for i in $(seq 60); do curl -sf http://127.0.0.1:$HP/api/v1/health >/dev/null && break; sleep 0.25; done
$CG adapter kuka-sim --id bar-kuka --patient input ${KUKA_ARGS:-} --connect tcp/127.0.0.1:$ZP >$tmp/kuka.log 2>&1 & pids="$pids $!"
$PY - "$HP" "$CG" "$tmp" <<'PY'
import json, os, subprocess, sys, threading, time, httpx
from websockets.sync.client import connect
hp, cg, tmp = sys.argv[1], sys.argv[2], sys.argv[3]
base = f"http://127.0.0.1:{hp}"
seeds = [int(x) for x in os.environ.get("SEEDS", "3,4,5,6,7,8").split(",")]
c = httpx.Client(base_url=base + "/api/v1", timeout=20)
r = c.post("/auth/login", json={"email": "c@clinic.test", "password": "correct-horse-battery"})
c.headers["X-CSRF-Token"] = r.json().get("csrf_token", "")
cookie = "; ".join(f"{k}={v}" for k, v in c.cookies.items())
for _ in range(60):
    if any(d["id"] == "bar-kuka" and d["online"] for d in c.get("/devices").json()): break
    time.sleep(0.5)
pid = c.post("/patients", json={"code": "LIVE-1", "side": "right", "sex": "male", "mass_kg": 75,
                                "upper_arm_m": 0.28, "forearm_m": 0.26, "hand_m": 0.19}).json()["id"]

def record(sid, stop):  # what the clinician's live view receives, one JSON line per message
    with connect(f"ws://127.0.0.1:{hp}/api/v1/sessions/{sid}/live", additional_headers={"Cookie": cookie},
                 max_size=2**24) as ws, open(f"{tmp}/live{sid}.jsonl", "w") as out:
        while not stop.is_set():
            try: m = ws.recv(timeout=1)
            except TimeoutError: continue
            except Exception: break
            out.write(json.dumps({"rx": time.time(), "m": json.loads(m)}) + "\n")

for seed in seeds:
    cfg = {"patient_id": pid, "device_id": "bar-kuka", "mode": "robot",
           "targets": {"infraspinatus": 0.10, "supraspinatus": 0.10}, "version": "controller",
           "balancer": "predictive", "margin": 0.05, "max_duration_s": 300}
    sid = c.post("/sessions", json=cfg).json()["id"]
    stop = threading.Event(); rec = threading.Thread(target=record, args=(sid, stop), daemon=True); rec.start()
    token = c.post(f"/sessions/{sid}/join").json()["token"]
    bot = subprocess.Popen([cg, "patient-bot", "--server", base, "--token", token, "--seed", str(seed)],
                           stdout=subprocess.DEVNULL, stderr=open(f"{tmp}/bot{seed}.err", "w"))
    time.sleep(2)
    for _ in range(240):
        r = c.post(f"/sessions/{sid}/start")
        if r.status_code < 300: break
        time.sleep(0.5)
    t0 = time.time(); s = {}
    while time.time() - t0 < 340:
        s = c.get(f"/sessions/{sid}").json()
        if s.get("state") in ("completed", "stopped", "safety_stop", "interrupted"): break
        time.sleep(2)
    time.sleep(1); stop.set(); rec.join(5)
    try: bot.wait(timeout=30)
    except subprocess.TimeoutExpired: bot.kill()
    res = s.get("result") or {}
    print(json.dumps({"session": sid, "seed": seed, "state": s.get("state"), "duration_s": res.get("duration_s"),
                      "overshoot": res.get("overshoot"), "end_reason": res.get("end_reason")}), flush=True)
PY
