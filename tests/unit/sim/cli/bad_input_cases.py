"""The bad-input corpus (issue 18): each case is an input, the one line it must give (a regex),
and its exit code. test_bad_input_corpus.py runs them; this module is only the table.

Placeholders: in texts and argv, {tmp} is the case's folder and {S} a valid scenario file there;
in the regexes, {f} is the input file's path (escaped). A scenario case's text is written to
{tmp}/case.yaml and given to `skyscout plan` unless the case names other arguments.
"""

from __future__ import annotations

from skyscout.gnc import uplink
from skyscout.gnc.missions import OnboardConfig

PACKET = uplink.encode(OnboardConfig()).hex()  # a valid packet

BASE = """\
name: corpus
map:
  extent_ne_m: [[0, 0], [1000, 1000]]
  no_fly:
    - {name: block, circle: {center_ne_m: [500, 500], radius_m: 80}}
start: {pos_ne_m: [100, 100], alt_m: 100, heading_deg: 0, airspeed_mps: 13}
goal: {pos_ne_m: [900, 900]}
duration_s: 60
"""

CAMPAIGN = """\
name: corpus-campaign
base: scenario.yaml
n_runs: 4
master_seed: 7
"""


def sub(old: str, new: str) -> str:
    assert old in BASE, old
    return BASE.replace(old, new, 1)


def add(text: str) -> str:
    return BASE + text


def csub(old: str, new: str) -> str:
    assert old in CAMPAIGN, old
    return CAMPAIGN.replace(old, new, 1)


L = r"{f}:\d+: "  # a located problem in the case's file

# (id, scenario text, expected line)
SCENARIO = [
    # ----- YAML itself -----
    ("yaml-syntax", "name: x\nmap: [1, 2\n", L + r"not valid YAML: .*"),
    ("yaml-tab-indent", "name: x\nmap:\n\t extent_ne_m: 1\n", r"{f}:\d+: not valid YAML: .*"),
    ("yaml-empty", "", r"{f}: the file is empty"),
    ("yaml-comment-only", "# nothing\n", r"{f}: the file is empty"),
    ("yaml-list-root", "- 1\n- 2\n", L + r"a scenario file is a mapping of sections \(got 'list'\)"),
    ("yaml-scalar-root", "hello\n", L + r"a scenario file is a mapping of sections \(got 'str'\)"),
    ("yaml-duplicate-key", add("duration_s: 70\n"), L + r"duration_s: duplicate key \(first on line 8\)"),
    ("yaml-duplicate-nested", sub("alt_m: 100,", "alt_m: 100, alt_m: 90,"), L + r"start.alt_m: duplicate key .*"),
    ("yaml-complex-key", add("? [a, b]\n: 1\n"), L + r"mapping keys must be plain names"),
    ("yaml-tag-python", add("description: !!python/object:os.system x\n"),
     L + r"description: YAML tags are not read here.*\(got 'tag:yaml.org,2002:python/object:os.system'\)"),
    ("yaml-tag-local", sub("duration_s: 60", "duration_s: !foo 60"), L + r"duration_s: YAML tags are not read here.*\(got '!foo'\)"),
    ("yaml-tag-int", sub("duration_s: 60", "duration_s: !!int 60"), L + r"duration_s: YAML tags are not read.*"),
    ("yaml-tag-map", sub("goal: {pos", "goal: !!map {pos"), L + r"goal: YAML tags are not read.*"),
    ("yaml-tag-key", add("!k seed: 1\n"), L + r"seed: YAML tags are not read here.*\(got '!k'\)"),
    ("yaml-tag-set", add("description: !!set {a: null}\n"), L + r"description: YAML tags are not read.*"),
    ("yaml-alias-bomb", "a: &a [x,x,x,x,x,x,x,x,x,x]\n" + "".join(
        f"{chr(98 + i)}: &{chr(98 + i)} [{','.join(['*' + chr(97 + i)] * 10)}]\n" for i in range(8)),
     L + r"more than 50000 values once aliases are expanded: .*\(an alias bomb\?\)"),
    ("yaml-alias-self", "name: &x [*x]\n", L + r"nested more than 40 levels deep.*"),
    ("yaml-deep-flow", "name: " + "[" * 5000 + "]" * 5000 + "\n", L + r"(not valid YAML|nested more than 40).*"),
    ("yaml-deep-block", "a:\n" + "".join(" " * i + "b:\n" for i in range(1, 200)), L + r"nested more than 40 levels deep.*"),
    ("yaml-too-many-values", "a: [" + "0," * 60000 + "]\n", L + r"more than 50000 values: an input file never needs so many"),
    ("yaml-100k-digit-int", sub("duration_s: 60", "duration_s: " + "9" * 100_000),
     L + r"duration_s: a number of 100000 characters: .*\(got '9999.*\(100002 characters\)\)"),
    ("yaml-100k-digit-float", sub("duration_s: 60", "duration_s: 1." + "5" * 100_000), L + r"duration_s: a number of .*"),
    ("yaml-nul-byte", "name: x\x00\n", r"{f}(:\d+)?: not valid YAML: .*"),
    ("yaml-bom", "\ufeff" + add("colour: red\n"), L + r"colour: unknown key \(got 'red'\)"),
    ("yaml-two-documents", BASE + "---\nname: y\n", r"{f}(:\d+)?: not valid YAML: .*"),
    # ----- structure and types -----
    ("unknown-top-key", add("colour: red\n"), L + r"colour: unknown key \(got .*\)"),
    ("unknown-nested-key", sub("heading_deg: 0,", "heading_deg: 0, hdg: 1,"), L + r"start.hdg: unknown key \(got .*\)"),
    ("missing-map", BASE.replace("map:\n  extent_ne_m: [[0, 0], [1000, 1000]]\n  no_fly:\n    - {name: block, circle: "
                                 "{center_ne_m: [500, 500], radius_m: 80}}\n", ""), L + r"map: required key is missing"),
    ("missing-start-alt", sub("alt_m: 100, ", ""), L + r"start.alt_m: required key is missing"),
    ("string-for-number", sub("alt_m: 100", "alt_m: high"), L + r"start.alt_m: Input should be a valid number.*\(got 'high'\)"),
    ("quoted-number", sub("alt_m: 100", "alt_m: '100'"), L + r"start.alt_m: Input should be a valid number.*\(got '100'\)"),
    ("bool-as-number", sub("duration_s: 60", "duration_s: true"), L + r"duration_s: Input should be a valid number.*\(got True\)"),
    ("bool-as-alt", sub("alt_m: 100", "alt_m: false"), L + r"start.alt_m: Input should be a valid number.*\(got False\)"),
    ("bool-as-seed", add("seed: true\n"), L + r"seed: Input should be a valid integer.*\(got True\)"),
    ("float-seed", add("seed: 1.5\n"), L + r"seed: Input should be a valid integer.*\(got 1.5\)"),
    ("null-for-number", sub("alt_m: 100", "alt_m: null"), L + r"start.alt_m: Input should be a valid number.*\(got None\)"),
    ("nan", sub("alt_m: 100", "alt_m: .nan"), L + r"start.alt_m: Input should be a finite number.*"),
    ("inf", sub("duration_s: 60", "duration_s: .inf"), L + r"duration_s: Input should be a finite number.*"),
    ("overflow-float", sub("duration_s: 60", "duration_s: 1e999"), L + r"duration_s: Input should be a finite number.*"),
    ("list-for-number", sub("alt_m: 100", "alt_m: [100]"), L + r"start.alt_m: Input should be a valid number.*"),
    ("vec-too-short", sub("pos_ne_m: [100, 100]", "pos_ne_m: [100]"), L + r"start.pos_ne_m: List should have at least 2 items.*"),
    ("vec-too-long", sub("pos_ne_m: [100, 100]", "pos_ne_m: [100, 100, 5]"), L + r"start.pos_ne_m: List should have at most 2.*"),
    ("vec-string", sub("pos_ne_m: [100, 100]", "pos_ne_m: [a, 100]"), L + r"start.pos_ne_m\[0\]: Input should be a valid number.*"),
    ("section-not-mapping", sub("goal: {pos_ne_m: [900, 900]}", "goal: 5"), L + r"goal: Input should be .*\(got 5\)"),
    ("plant-unknown", add("plant: xplane\n"), L + r"plant: Input should be 'jsbsim' or 'linear' \(got 'xplane'\)"),
    ("heuristic-unknown", add("planner: {heuristic: magic}\n"), L + r"planner.heuristic: Input should be .*\(got 'magic'\)"),
    ("seed-negative", add("seed: -1\n"), L + r"seed: Input should be greater than or equal to 0 \(got -1\)"),
    ("seed-too-big", add("seed: 9223372036854775808\n"), L + r"seed: Input should be less than or equal to 9223372036854775807.*"),
    # ----- names -----
    ("name-absolute", sub("name: corpus", "name: /abs/x"), L + r"name: must be a plain file name \(it names the output folder\).*\(got '/abs/x'\)"),
    ("name-dotdot", sub("name: corpus", "name: ../../x"), L + r"name: must be a plain file name.*\(got '../../x'\)"),
    ("name-slash", sub("name: corpus", "name: a/b"), L + r"name: must be a plain file name.*"),
    ("name-dot", sub("name: corpus", "name: '.'"), L + r"name: must be a plain file name.*"),
    ("name-hidden", sub("name: corpus", "name: .hidden"), L + r"name: must be a plain file name.*"),
    ("name-empty", sub("name: corpus", "name: ''"), L + r"name: must be a plain file name.*\(got ''\)"),
    ("name-space", sub("name: corpus", "name: my flight"), L + r"name: must be a plain file name.*"),
    ("name-backslash", sub("name: corpus", "name: 'a\\\\b'"), L + r"name: must be a plain file name.*"),
    ("name-too-long", sub("name: corpus", "name: " + "a" * 101), L + r"name: must be a plain file name.*"),
    ("name-number", sub("name: corpus", "name: 42"), L + r"name: Input should be a valid string \(got 42\)"),
    ("name-newline", sub("name: corpus", 'name: "a\\nb"'), L + r"name: must be a plain file name.*"),
    ("name-dash-first", sub("name: corpus", "name: -rf"), L + r"name: must be a plain file name.*"),
    # ----- ranges -----
    ("alt-zero", sub("alt_m: 100", "alt_m: 0"), L + r"start.alt_m: Input should be greater than 0 \(got 0\)"),
    ("airspeed-low", sub("airspeed_mps: 13", "airspeed_mps: 5"), L + r"start.airspeed_mps: Input should be greater than or equal to 8.*"),
    ("airspeed-high", sub("airspeed_mps: 13", "airspeed_mps: 50"), L + r"start.airspeed_mps: Input should be less than or equal to 30.*"),
    ("heading-out", sub("heading_deg: 0", "heading_deg: 720"), L + r"start.heading_deg: Input should be less than or equal to 360.*"),
    ("duration-zero", sub("duration_s: 60", "duration_s: 0"), L + r"duration_s: Input should be greater than 0 \(got 0\)"),
    ("duration-huge", sub("duration_s: 60", "duration_s: 1e9"), L + r"duration_s: Input should be less than or equal to 7200.*"),
    ("grid-negative", add("planner: {grid_m: -20}\n"), L + r"planner.grid_m: Input should be greater than 0 \(got -20\)"),
    ("grid-vs-radius", add("planner: {grid_m: 100, search_radius_m: 60}\n"), L + r"planner.grid_m: must be smaller than planner.search_radius_m \(60\) \(got 100.0\)"),
    ("bins-few", add("planner: {heading_bins: 2}\n"), L + r"planner.heading_bins: Input should be greater than or equal to 4.*"),
    ("origin-lat", add("origin: {lat_deg: 91}\n"), L + r"origin.lat_deg: Input should be less than or equal to 90.*"),
    ("wind-speed", add("wind: {speed_mps: 40}\n"), L + r"wind.speed_mps: Input should be less than or equal to 30.*"),
    ("wind-turbulence", add("wind: {turbulence: hurricane}\n"), L + r"wind.turbulence: Input should be .*\(got 'hurricane'\)"),
    ("crosswind-exceeds", sub("heading_deg: 0,", "heading_deg: 0,").replace("airspeed_mps: 13", "airspeed_mps: 9") +
     "wind: {speed_mps: 20, from_deg: 90}\n", L + r"wind.speed_mps: the crosswind at the start exceeds start.airspeed_mps.*"),
    ("mission-number", add("mission: {number: 7}\n"), L + r"mission.number: Input should be less than or equal to 4.*"),
    ("mission4-no-goal", sub("goal: {pos_ne_m: [900, 900]}\n", ""), L + r"mission.number: mission 4 flies a plan and needs a goal section \(got 4\)"),
    ("loiter-small", add("mission: {loiter_radius_m: 5}\n"), L + r"mission: .*\|radius\| must be at least 10 m.*"),
    ("target-height-low", add("mission: {target_height_m: 5}\n"), L + r"mission.target_height_m: Input should be greater than or equal to 10.*"),
    ("cruise-low", add("mission: {cruise_airspeed_mps: 1}\n"), L + r"mission.cruise_airspeed_mps: Input should be greater than or equal to 5.*"),
    ("uplink-bad-field", add("uplink: [{t_s: 5, fields: {loiter_r_m: 1e9}}]\n"), L + r"uplink\[0\].fields: loiter_r_m: .*"),
    ("uplink-unknown-field", add("uplink: [{t_s: 5, fields: {warp: 1}}]\n"), L + r"uplink\[0\].fields: warp: unknown key.*"),
    ("uplink-time", add("uplink: [{t_s: -1, fields: {}}]\n"), L + r"uplink\[0\].t_s: Input should be greater than or equal to 0.*"),
    # ----- geometry -----
    ("extent-unordered", sub("[[0, 0], [1000, 1000]]", "[[1000, 1000], [0, 0]]"), L + r"map: extent_ne_m must be \[\[north_min.*"),
    ("extent-huge", sub("[[0, 0], [1000, 1000]]", "[[0, 0], [1e7, 1e7]]"),
     L + r"map.extent_ne_m: the planner's lattice would have 6e\+12 cells .*more than 5,000,000.*"),
    ("extent-1e300", sub("[[0, 0], [1000, 1000]]", "[[-1e300, -1e300], [1e300, 1e300]]"), L + r"map.extent_ne_m: the planner's lattice would have inf cells.*"),
    ("extent-fine-grid", sub("[[0, 0], [1000, 1000]]", "[[0, 0], [20000, 20000]]") + "planner: {grid_m: 5, search_radius_m: 15, heading_bins: 360}\n",
     L + r"map.extent_ne_m: the planner's lattice would have .* cells.*"),
    ("start-outside", sub("pos_ne_m: [100, 100]", "pos_ne_m: [-50, 100]"), L + r"start.pos_ne_m: outside map.extent_ne_m \(got \[-50.0, 100.0\]\)"),
    ("goal-outside", sub("pos_ne_m: [900, 900]", "pos_ne_m: [900, 1900]"), L + r"goal.pos_ne_m: outside map.extent_ne_m.*"),
    ("goal-in-zone", sub("pos_ne_m: [900, 900]", "pos_ne_m: [500, 500]"), L + r"goal.pos_ne_m: inside a no-fly zone.*"),
    ("start-near-zone", sub("pos_ne_m: [100, 100]", "pos_ne_m: [500, 410]"), L + r"start.pos_ne_m: within planner.margin_m.*"),
    ("zone-two-shapes", sub("circle: {center_ne_m: [500, 500], radius_m: 80}",
                            "circle: {center_ne_m: [500, 500], radius_m: 80}, polygon_ne_m: [[1, 1], [2, 2], [1, 2]]"),
     L + r"map.no_fly\[0\]: a zone has exactly one of polygon_ne_m or circle \(got .*\)"),
    ("zone-no-shape", sub("circle: {center_ne_m: [500, 500], radius_m: 80}", "name2: x"), L + r"map.no_fly\[0\].name2: unknown key \(got .*\)"),
    ("circle-radius-zero", sub("radius_m: 80", "radius_m: 0"), L + r"map.no_fly\[0\].circle.radius_m: Input should be greater than 0.*"),
    ("polygon-two-vertices", sub("circle: {center_ne_m: [500, 500], radius_m: 80}", "polygon_ne_m: [[400, 400], [600, 600]]"),
     L + r"map.no_fly\[0\].*"),
    # ----- heights, threats, expectations (accepted but wrong before issue 18) -----
    ("start-below-terrain", sub("  no_fly:", "  terrain_alt_m: 150\n  no_fly:"),
     L + r"start.alt_m: is at or below the ground \(map.terrain_alt_m 150 m\).*\(got 100.0\)"),
    ("start-at-terrain", sub("  no_fly:", "  terrain_alt_m: 100\n  no_fly:"), L + r"start.alt_m: is at or below the ground.*"),
    ("target-below-terrain", sub("  no_fly:", "  terrain_alt_m: 50\n  no_fly:").replace("alt_m: 100,", "alt_m: 100,") +
     "mission: {target_height_m: 40}\n", L + r"mission.target_height_m: is at or below the ground \(map.terrain_alt_m 50 m\).*\(got 40.0\)"),
    ("threat-over-start", add("threats: {zones: [{circle: {center_ne_m: [100, 100], radius_m: 50}}]}\n"),
     L + r"threats.zones\[0\].appear_s: the zone covers start.pos_ne_m from t = 0 s.*\(got 0.0\)"),
    ("threat-polygon-over-start", add("threats: {zones: [{polygon_ne_m: [[50, 50], [50, 150], [150, 150], [150, 50]]}]}\n"),
     L + r"threats.zones\[0\].appear_s: the zone covers start.pos_ne_m from t = 0 s.*"),
    ("threat-onpath-over-start", add("threats: {zones: [{on_path: {ahead_m: 20, radius_m: 100}}]}\n"),
     L + r"threats.zones\[0\].appear_s: the zone covers start.pos_ne_m from t = 0 s.*"),
    ("threat-two-shapes", add("threats: {zones: [{circle: {center_ne_m: [300, 300], radius_m: 5}, on_path: {ahead_m: 5, radius_m: 5}}]}\n"),
     L + r"threats.zones\[0\]: a threat has exactly one of polygon_ne_m, circle or on_path \(got .*\)"),
    ("threat-appear-negative", add("threats: {zones: [{circle: {center_ne_m: [300, 300], radius_m: 5}, appear_s: -1}]}\n"),
     L + r"threats.zones\[0\].appear_s: Input should be greater than or equal to 0.*"),
    ("replan-budget", add("threats: {replan: {budget_s: 0}}\n"), L + r"threats.replan.budget_s: Input should be greater than 0.*"),
    ("expect-status-unknown", add("expect: {status: flying_great}\n"), L + r"expect.status: must be one of ok, .*\(got 'flying_great'\)"),
    ("expect-status-number", add("expect: {status: 1}\n"), L + r"expect.status: .*"),
    ("expect-status-band", add("expect: {status: {min: 1}}\n"), L + r"expect.status: must be one of .*"),
    ("expect-reached-string", add("expect: {reached_goal: \"true\"}\n"), L + r"expect.reached_goal: must be true or false \(unquoted\) \(got 'true'\)"),
    ("expect-reached-yes", add("expect: {reached_goal: yes}\n"), L + r"expect.reached_goal: must be true or false \(unquoted\) \(got 'yes'\)"),
    ("expect-band-min-max", add("expect: {xte_max_m: {min: 5, max: 1}}\n"), L + r"expect.xte_max_m.min: is above max \(1\): the band can never hold \(got 5.0\)"),
    ("expect-band-window", add("expect: {alt_m: {min: 90, after_s: 50, until_s: 10}}\n"),
     L + r"expect.alt_m.until_s: is before after_s \(50 s\): the window is empty \(got 10.0\)"),
    ("expect-band-empty", add("expect: {xte_max_m: {}}\n"), L + r"expect.xte_max_m: a band needs min or max"),
    ("expect-unknown-metric", add("expect: {happiness: {min: 1}}\n"), L + r"expect.happiness: unknown metric or channel"),
    ("expect-plain-number", add("expect: {xte_max_m: 5}\n"), L + r"expect.xte_max_m: .*"),
    ("expect-band-key", add("expect: {xte_max_m: {maximum: 5}}\n"), L + r"expect.xte_max_m.maximum: unknown key \(got .*\)"),
    ("expect-after-negative", add("expect: {alt_m: {min: 1, after_s: -5}}\n"), L + r"expect.alt_m.after_s: Input should be greater than or equal to 0.*"),
    # ----- gains: physical bounds -----
    ("guidance-bank-limit", add("guidance: {bank_limit_deg: 80}\n"), L + r"guidance.bank_limit_deg: must be in \(0, 60\]: a steady 60 deg bank is 2 g.*\(got 80\)"),
    ("guidance-bank-zero", add("guidance: {bank_limit_deg: 0}\n"), L + r"guidance.bank_limit_deg: must be in \(0, 60\].*"),
    ("guidance-gamma", add("guidance: {gamma_limit_deg: 45}\n"), L + r"guidance.gamma_limit_deg: must be in \(0, 30\].*"),
    ("guidance-descent", add("guidance: {descent_limit_deg: -20}\n"), L + r"guidance.descent_limit_deg: must be in \(0, 30\]: a small UAV's descent.*\(got -20\)"),
    ("guidance-k-gamma", add("guidance: {k_gamma_radpm: 5000}\n"), L + r"guidance.k_gamma_radpm: must be in \(0, 1\].*"),
    ("guidance-gravity", add("guidance: {g_mps2: 1.6}\n"), L + r"guidance.g_mps2: must be in \[9.7, 9.9\]: gravity.*"),
    ("guidance-damping", add("guidance: {loiter_damping: 9000}\n"), L + r"guidance.loiter_damping: must be in \[0.1, 2\].*"),
    ("guidance-adapt", add("guidance: {turn_adapt_frac: 3}\n"), L + r"guidance.turn_adapt_frac: must be in \[0, 0.5\].*"),
    ("guidance-latency", add("guidance: {gps_latency_s: 100}\n"), L + r"guidance.gps_latency_s: must be in \[0, 2\].*"),
    ("guidance-ratio", add("guidance: {l1_speed_ratio_max: 0.5}\n"), L + r"guidance.l1_speed_ratio_max: must be in \[1, 5\].*"),
    ("guidance-bool", add("guidance: {l1_speed_schedule: 1}\n"), L + r"guidance.l1_speed_schedule: Input should be a valid boolean.*"),
    ("guidance-unknown", add("guidance: {l2_gain: 1}\n"), L + r"guidance.l2_gain: unknown key \(got .*\)"),
    ("autopilot-kp", add("autopilot: {bank_kp: 9999}\n"), L + r"autopilot.bank_kp: must be in \[0, 10\].*"),
    ("autopilot-negative", add("autopilot: {pitch_kp: -1}\n"), L + r"autopilot.pitch_kp: must be in \[0, 10\].*"),
    ("autopilot-surface", add("autopilot: {aileron_limit_deg: 90}\n"), L + r"autopilot.aileron_limit_deg: must be in \(0, 45\].*"),
    ("autopilot-speed-kp", add("autopilot: {speed_kp_norm_per_mps: 50}\n"), L + r"autopilot.speed_kp_norm_per_mps: must be in \[0, 2\].*"),
    ("autopilot-int", add("autopilot: {speed_int_limit_m: 1e6}\n"), L + r"autopilot.speed_int_limit_m: must be in \[0, 1000\].*"),
    ("autopilot-string", add("autopilot: {bank_kp: high}\n"), L + r"autopilot.bank_kp: Input should be a valid number.*"),
    ("autopilot-law", add("autopilot: {longitudinal: energy}\n"), L + r"autopilot.longitudinal: Input should be 'thesis' or 'tecs' \(got 'energy'\)"),
    ("autopilot-vdot-tau", add("autopilot: {tecs_vdot_tau_s: 60}\n"), L + r"autopilot.tecs_vdot_tau_s: must be in \[0, 5\]: a filter.*\(got 60.*\)"),
    ("autopilot-vdot-tau-negative", add("autopilot: {tecs_vdot_tau_s: -0.05}\n"), L + r"autopilot.tecs_vdot_tau_s: must be in \[0, 5\].*"),
    # ----- sensors: physical bounds -----
    ("sensor-latency", add("sensors: {gps: {latency_s: 1e6}}\n"), L + r"sensors.gps.latency_s: must be at most 2 s: .*\(got 1000000.0\)"),
    ("sensor-rate-zero", add("sensors: {gps: {rate_hz: 0}}\n"), L + r"sensors.gps.rate_hz: must be > 0 Hz or None \(got 0.0\)"),
    ("sensor-rate-huge", add("sensors: {gyro: {rate_hz: 1e9}}\n"), L + r"sensors.gyro.rate_hz: must be at most 1000 Hz.*"),
    ("sensor-negative", add("sensors: {baro: {noise_pa: -1}}\n"), L + r"sensors.baro.noise_pa: must be finite and >= 0 \(got -1.0\)"),
    ("sensor-noise-huge", add("sensors: {baro: {noise_pa: 1e7}}\n"), L + r"sensors.baro.noise_pa: must be at most 1000 Pa.*"),
    ("sensor-gps-sigma", add("sensors: {gps: {pos_sigma_m: 1e5}}\n"), L + r"sensors.gps.pos_sigma_m: must be at most 100 m.*"),
    ("sensor-lag", add("sensors: {airspeed: {lag_s: 60}}\n"), L + r"sensors.airspeed.lag_s: must be at most 2 s.*"),
    ("sensor-angle", add("sensors: {ahrs: {noise_rad: 10}}\n"), L + r"sensors.ahrs.noise_rad: must be at most 1.5708 rad.*"),
    ("sensor-bool-rate", add("sensors: {gps: {rate_hz: true}}\n"), L + r"sensors.gps.rate_hz: must be a number \(got True\)"),
    ("sensor-number-switch", add("sensors: {gps: {extrapolate: 1}}\n"), L + r"sensors.gps.extrapolate: must be true or false \(got 1.0\)"),
    ("sensor-unknown-sensor", add("sensors: {lidar: {rate_hz: 5}}\n"), L + r"sensors.lidar: unknown key"),
    ("sensor-unknown-key", add("sensors: {gps: {rate: 5}}\n"), L + r"sensors.gps: unknown keys \['rate'\].*"),
    ("sensor-profile", add("sensors: {profile: perfect}\n"), L + r"sensors.profile: Input should be 'ideal' or 'fcc'.*"),
    ("sensor-corr", add("sensors: {gps: {pos_corr_time_s: 0}}\n"), L + r"sensors.gps.pos_corr_time_s: must be > 0 s.*"),
]

# (id, campaign text (scenario.yaml beside it is BASE unless the text is a pair), expected line)
CAMPAIGN_CASES = [
    ("campaign-yaml-syntax", "name: x\nbase: [\n", r"{f}:\d+: not valid YAML: .*"),
    ("campaign-tag", CAMPAIGN + "description: !!python/name:os.system x\n", L + r"description: YAML tags are not read.*"),
    ("campaign-alias-bomb", "a: &a [x,x,x,x,x,x,x,x,x,x]\n" + "".join(
        f"{chr(98 + i)}: &{chr(98 + i)} [{','.join(['*' + chr(97 + i)] * 10)}]\n" for i in range(8)), L + r"more than 50000 values.*"),
    ("campaign-duplicate", CAMPAIGN + "n_runs: 5\n", L + r"n_runs: duplicate key.*"),
    ("campaign-unknown", CAMPAIGN + "colour: red\n", L + r"colour: unknown key \(got .*\)"),
    ("campaign-missing-base", csub("base: scenario.yaml\n", ""), L + r"base: required key is missing"),
    ("campaign-base-missing-file", csub("base: scenario.yaml", "base: nothing.yaml"), L + r"base: no such scenario file.*"),
    ("campaign-runs-zero", csub("n_runs: 4", "n_runs: 0"), L + r"n_runs: Input should be greater than or equal to 1.*"),
    ("campaign-runs-huge", csub("n_runs: 4", "n_runs: 10000000000"), L + r"n_runs: Input should be less than or equal to 1000000.*"),
    ("campaign-runs-digits", csub("n_runs: 4", "n_runs: " + "1" * 5000), L + r"n_runs: a number of 5000 characters.*"),
    ("campaign-seed-bool", csub("master_seed: 7", "master_seed: true"), L + r"master_seed: Input should be a valid integer.*"),
    ("campaign-override-breaks", CAMPAIGN + "overrides: {duration_s: -1}\n", L + r"overrides: makes the base scenario invalid: duration_s: .*"),
    ("campaign-base-bad-name", ("name: ../../x\n" + BASE.split("\n", 1)[1], CAMPAIGN),
     r".*scenario.yaml:\d+: name: must be a plain file name.*"),
    ("campaign-base-below-ground", (BASE.replace("  no_fly:", "  terrain_alt_m: 200\n  no_fly:"), CAMPAIGN),
     r".*scenario.yaml:\d+: start.alt_m: is at or below the ground.*"),
    ("campaign-wall-limit", CAMPAIGN + "wall_limit_s: 0\n", L + r"wall_limit_s: Input should be greater than 0.*"),
    ("campaign-empty", "", r"{f}: the file is empty"),
    ("campaign-list", "- 1\n", r"{f}(:\d+)?: .*"),
]

BOMB = "[" * 100_000 + "]" * 100_000
# (id, argv after `skyscout uplink`, expected line); {tmp} files: see test_bad_input_corpus.UPLINK_FILES
UPLINK = [
    ("uplink-decode-not-hex", ["decode", "zz"], r"uplink: packet: not a hex string of whole bytes \(got 'zz'\)"),
    ("uplink-decode-odd", ["decode", "abc"], r"uplink: packet: not a hex string of whole bytes.*"),
    ("uplink-decode-short", ["decode", "00" * 10], r"uplink: packet: wrong length, expected 120 bytes \(got 10\)"),
    ("uplink-decode-empty", ["decode", ""], r"uplink: packet: wrong length, expected 120 bytes \(got 0\)"),
    ("uplink-decode-header", ["decode", "00000000" + PACKET[8:]], r"uplink: header: wrong header, expected 1000 \(got 0\)"),
    ("uplink-decode-huge", ["decode", PACKET + "00" * 500_000], r"uplink: packet: wrong length, expected 120 bytes \(got 500120\)"),
    ("uplink-decode-reserved", ["decode", PACKET[:-2] + "01"], r"uplink: reserved: bytes 61-120 must be zero \(got 1 non-zero, at byte 120\)"),
    ("uplink-decode-colons", ["decode", ":".join([PACKET[:-2], "zz"])], r"uplink: packet: not a hex string of whole bytes.*"),
    ("uplink-decode-long-junk", ["decode", "x" * 100_000], r"uplink: packet: not a hex string .*\.\.\.\)"),
    ("uplink-encode-not-json", ["encode", "{mission: 3}"], r"uplink:1: not valid JSON: .*"),
    ("uplink-encode-list", ["encode", "[1, 2]"], r"uplink: config: must be an object of fields \(got list\)"),
    ("uplink-encode-number", ["encode", "3"], r"uplink: config: must be an object of fields \(got int\)"),
    ("uplink-encode-unknown", ["encode", '{"warp": 9}'], r"uplink: warp: unknown key, expected one of .*\(got 9\)"),
    ("uplink-encode-duplicate", ["encode", '{"mission": 3, "mission": 4}'], r"uplink: mission: duplicate key \(a field is given once\)"),
    ("uplink-encode-nested-dup", ["encode", '{"loiter_r_m": 100, "loiter_r_m": 100}'], r"uplink: loiter_r_m: duplicate key.*"),
    ("uplink-encode-bool", ["encode", '{"mission": true}'], r"uplink: mission: must be an integer \(got True\)"),
    ("uplink-encode-nan", ["encode", '{"loiter_r_m": NaN}'], r"uplink: loiter_r_m: must be finite \(got nan\)"),
    ("uplink-encode-inf", ["encode", '{"loiter_r_m": 1e400}'], r"uplink: loiter_r_m: must be finite \(got inf\)"),
    ("uplink-encode-range", ["encode", '{"mission": 9}'], r"uplink: mission: .*\(got 9\)"),
    ("uplink-encode-deep", ["encode", BOMB], r"uplink: the fields are 200000 characters: one packet's fields need ~400"),
    ("uplink-encode-deep-small", ["encode", "[" * 30_000 + "]" * 30_000], r"uplink: not valid JSON for a packet: nested too deeply.*"),
    ("uplink-encode-digits", ["encode", '{"mission": ' + "9" * 10_000 + "}"], r"uplink: not valid JSON for a packet: Exceeds the limit .*"),
    ("uplink-file-missing", ["encode", "@{tmp}/none.json"], r".*/none.json: cannot read file: No such file or directory"),
    ("uplink-file-folder", ["encode", "@{tmp}"], r".*: is a folder, not a file"),
    ("uplink-file-binary", ["encode", "@{tmp}/junk.bin"], r".*/junk.bin: is not UTF-8 text \(byte \d+ is 0x[0-9a-f]{2}\)"),
    ("uplink-file-fifo", ["encode", "@{tmp}/fifo"], r".*/fifo: is not a regular file \(a pipe, a device or a socket\)"),
    ("uplink-file-devzero", ["encode", "@/dev/zero"], r"/dev/zero: is not a regular file \(a pipe, a device or a socket\)"),
    ("uplink-file-huge", ["encode", "@{tmp}/huge.json"], r".*/huge.json: is larger than the 64 KiB an input file may be \(.* MiB\)"),
    ("uplink-file-empty", ["encode", "@{tmp}/empty.json"], r".*/empty.json:1: not valid JSON: Expecting value"),
    ("uplink-file-dup", ["encode", "@{tmp}/dup.json"], r".*/dup.json: mission: duplicate key.*"),
    ("uplink-no-action", [], r"skyscout uplink: error: the following arguments are required: ACTION|skyscout uplink: .*required.*"),
]

# (id, argv with {tmp}/{S}, expected line, exit code)
CLI = [
    ("cli-no-command", [], r"skyscout: the following arguments are required: COMMAND", 2),
    ("cli-unknown-command", ["bogus"], r"skyscout: argument COMMAND: invalid choice: 'bogus'.*", 2),
    ("cli-fly-no-scenario", ["fly"], r"skyscout fly: the following arguments are required: scenario", 2),
    ("cli-plan-planner", ["plan", "{S}", "--planner", "dijkstra"], r"skyscout plan: argument --planner: invalid choice.*", 2),
    ("cli-plan-heuristic", ["plan", "{S}", "--heuristic", "guess"], r"skyscout plan: argument --heuristic: invalid choice.*", 2),
    ("cli-fly-plant", ["fly", "{S}", "--plant", "xplane"], r"skyscout fly: argument --plant: invalid choice.*", 2),
    ("cli-seed-negative", ["fly", "{S}", "--seed", "-3"], r"skyscout fly: argument --seed: must be >= 0 \(got -3\)", 2),
    ("cli-seed-text", ["fly", "{S}", "--seed", "abc"], r"skyscout fly: argument --seed: expected a whole number \(got 'abc'\)", 2),
    ("cli-seed-float", ["fly", "{S}", "--seed", "1e3"], r"skyscout fly: argument --seed: expected a whole number \(got '1e3'\)", 2),
    ("cli-seed-too-big", ["fly", "{S}", "--seed", str(2**63)], r"skyscout fly: argument --seed: must be at most 9223372036854775807 .*\(got 9223372036854775808\)", 2),
    ("cli-seed-100k-digits", ["fly", "{S}", "--seed", "9" * 100_000], r"skyscout fly: argument --seed: must be at most .*\(100000 characters\)'\)", 2),
    ("cli-run-missing", ["replay", "{tmp}"], r"skyscout replay: the following arguments are required: --run", 2),
    ("cli-run-huge", ["replay", "{tmp}", "--run", "99999999"], r"skyscout replay: argument --run: must be at most 1000000.*", 2),
    ("cli-workers-huge", ["campaign", "{tmp}/c.yaml", "--workers", "100000"], r"skyscout campaign: argument --workers: must be at most 1024.*", 2),
    ("cli-unknown-option", ["plan", "{S}", "--colour", "red"], r"skyscout: unrecognized arguments: --colour red", 2),
    ("cli-scenario-missing", ["plan", "{tmp}/none.yaml"], r".*none.yaml.*", 2),
    ("cli-scenario-folder", ["plan", "{tmp}/sub"], r".*sub: is a folder, not a file", 2),
    ("cli-scenario-fifo", ["plan", "{tmp}/fifo"], r".*fifo: is not a regular file \(a pipe, a device or a socket\)", 2),
    ("cli-scenario-devzero", ["plan", "/dev/zero"], r"/dev/zero: is not a regular file \(a pipe, a device or a socket\)", 2),
    ("cli-scenario-huge", ["plan", "{tmp}/huge.yaml"], r".*huge.yaml: is larger than the 1 MiB an input file may be \(2 MiB\)", 2),
    ("cli-scenario-binary", ["plan", "{tmp}/junk.bin"], r".*junk.bin: is not UTF-8 text.*", 2),
    ("cli-campaign-fifo", ["campaign", "{tmp}/fifo"], r".*fifo: is not a regular file.*", 2),
    ("cli-rrd-is-csv", ["fly", "{S}", "--out", "{tmp}/o", "--rrd", "{tmp}/o/trajectory.csv"],
     r"--rrd: names the same file as --out's trajectory.csv: one would replace the other \(got '.*/o/trajectory.csv'\)", 2),
    ("cli-rrd-is-metrics", ["fly", "{S}", "--out", "{tmp}/o", "--rrd", "{tmp}/o/metrics.json"],
     r"--rrd: names the same file as --out's metrics.json.*", 2),
    ("cli-rrd-is-plan", ["fly", "{S}", "--out", "{tmp}/o", "--rrd", "{tmp}/o/./plan.json"], r"--rrd: names the same file as --out's plan.json.*", 2),
    ("cli-rrd-is-out", ["fly", "{S}", "--out", "{tmp}/o", "--rrd", "{tmp}/o"], r"--rrd: names the same file as the --out folder.*", 2),
    ("cli-rrd-default-out", ["fly", "{S}", "--rrd", "out/corpus/trajectory.csv"], r"--rrd: names the same file as --out's trajectory.csv.*", 2),
    ("cli-replay-rrd-is-csv", ["replay", "{tmp}/camp", "--run", "0", "--out", "{tmp}/o", "--rrd", "{tmp}/o/trajectory.csv"],
     r"--rrd: names the same file as --out's trajectory.csv.*", 2),
    ("cli-plan-json-png", ["plan", "{S}", "--json", "{tmp}/a", "--png", "{tmp}/a"], r"--png: names the same file as --json.*", 2),
    ("cli-plan-qgc-wpl", ["plan", "{S}", "--qgc", "{tmp}/m", "--wpl", "{tmp}/m"], r"--wpl: names the same file as --qgc.*", 2),
    ("cli-plan-rrd-json", ["plan", "{S}", "--json", "{tmp}/p.json", "--rrd", "{tmp}/x/../p.json"], r"--rrd: names the same file as --json.*", 2),
    ("cli-plan-symlink", ["plan", "{S}", "--json", "{tmp}/p.json", "--png", "{tmp}/link.json"], r"--png: names the same file as --json.*", 2),
    ("cli-fidelity-same", ["fidelity", "--json", "{tmp}/f", "--png", "{tmp}/f"], r"--png: names the same file as --json.*", 2),
    ("cli-out-is-file", ["fly", "{S}", "--out", "{S}"], r"--out: is a file, not a folder.*", 2),
    ("cli-json-is-folder", ["plan", "{S}", "--json", "{tmp}"], r"--json: is a folder, not a file.*", 2),
    ("cli-json-under-file", ["plan", "{S}", "--json", "{S}/p.json"], r"--json: .* is a file, not a folder.*", 2),
    ("cli-json-device", ["plan", "{S}", "--json", "/dev/null"], r"--json: is not a regular file \(a device or a pipe\).*", 2),
    # campaign --scheduler, --runs; replay of what is not a campaign folder (issue 18)
    ("cli-scheduler-not-url", ["campaign", "{tmp}/c.yaml", "--scheduler", "foo"], r"--scheduler: expected tcp://HOST:PORT, the address of a Dask scheduler \(got 'foo'\)", 2),
    ("cli-scheduler-http", ["campaign", "{tmp}/c.yaml", "--scheduler", "http://localhost:8786"], r"--scheduler: expected tcp://HOST:PORT.*\(got 'http://localhost:8786'\)", 2),
    ("cli-scheduler-no-port", ["campaign", "{tmp}/c.yaml", "--scheduler", "tcp://localhost"], r"--scheduler: expected tcp://HOST:PORT.*", 2),
    ("cli-scheduler-port-0", ["campaign", "{tmp}/c.yaml", "--scheduler", "tcp://localhost:0"], r"--scheduler: the port must be 1..65535 \(got 'tcp://localhost:0'\)", 2),
    ("cli-scheduler-port-big", ["campaign", "{tmp}/c.yaml", "--scheduler", "tcp://localhost:70000"], r"--scheduler: the port must be 1..65535.*", 2),
    ("cli-scheduler-empty", ["campaign", "{tmp}/c.yaml", "--scheduler", ""], r"--scheduler: expected tcp://HOST:PORT.*\(got ''\)", 2),
    ("cli-scheduler-huge", ["campaign", "{tmp}/c.yaml", "--scheduler", "tcp://" + "h" * 100_000 + ":1"], r"--scheduler: the host name is longer than 253 characters \(got 'tcp://hhh.*\(100010 characters\)\)", 2),
    ("cli-scheduler-refused", ["campaign", "{tmp}/c.yaml", "--scheduler", "tcp://127.0.0.1:1"], r"--scheduler: cannot reach a Dask scheduler at 127.0.0.1:1: .*\(got 'tcp://127.0.0.1:1'\)", 2),
    ("cli-runs-zero", ["campaign", "{tmp}/c.yaml", "--runs", "0"], r"--runs: must be 1..1000000 \(a campaign's n_runs\) \(got 0\)", 2),
    ("cli-runs-huge", ["campaign", "{tmp}/c.yaml", "--runs", "2000000"], r"skyscout campaign: argument --runs: must be at most 1000000.*", 2),
    ("cli-runs-text", ["campaign", "{tmp}/c.yaml", "--runs", "many"], r"skyscout campaign: argument --runs: expected a whole number \(got 'many'\)", 2),
    ("cli-replay-file", ["replay", "{S}", "--run", "0"], r".*scenario.yaml: is a file, not a campaign folder", 2),
    ("cli-replay-no-manifest", ["replay", "{tmp}/sub", "--run", "0"], r".*sub: not a campaign folder \(no manifest.json\)", 2),
    ("cli-replay-no-folder", ["replay", "{tmp}/nowhere", "--run", "0"], r".*nowhere: no such campaign folder", 2),
]
