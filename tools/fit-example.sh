#!/usr/bin/env bash
# The worked example of docs/simulator.md, "Fitting the model to your own cuts": synthetic logs of
# a cucumber whose toughness, stiffness and friction differ from the library's (x1.5, x0.7, x1.2),
# cut by the simulator with its sensor noise, each slice's own toughness field, at 100 Hz and at
# 250 Hz; fitted from the library's prior on three logs, a fourth held out.
# usage: tools/fit-example.sh [OUT_DIR]   (default out/fit-example; needs a build in build/)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
out="${1:-$here/out/fit-example}"
bin="${BUILD_DIR:-$here/build}/bin"
mkdir -p "$out"
foods="$out/foods_truth.toml"
cp "$here/firmware_cfg/foods.toml" "$foods"
cat >> "$foods" <<'TOML'

[food.cucumber_truth]        # cucumber with r_j_m2 x1.5, e_pa x0.7, mu x1.2
label = "fruit"
shape = "cylinder"
diameter_m = 0.035
e_pa = 1.75e6
sigma_y_pa = 1.0e5
r_j_m2 = 165.0
skin_r_j_m2 = 450.0
skin_t_m = 0.0015
delta_i_m = 0.0015
mu = 0.6
chi = 0.6
TOML
sed -e 's|^period_ms = 10.0 |period_ms = 4.0 |' "$here/firmware_cfg/robocut.toml" > "$out/robocut_250hz.toml"
i=0
for spec in "-13 0.4 100" "-16 0.8 250" "-22 1.6 100" "-19 1.2 100"; do
  read -r fz vs hz <<< "$spec"
  i=$((i + 1))
  cfgs=()
  [ "$hz" = 250 ] && cfgs=(--config "$out/robocut_250hz.toml")
  "$bin/robocut-sim" --foods "$foods" "${cfgs[@]}" cut --food cucumber_truth --knife fruit \
    --fz "$fz" --vs "$vs" --seed "$i" --nominal --log "$out/cut$i.csv" > /dev/null
done
"$bin/robocut-sim" fit --food cucumber --log "$out/cut1.csv" "$out/cut2.csv" "$out/cut3.csv" \
  --holdout "$out/cut4.csv" --out "$out/cucumber_fit.toml" --plot "$out/fit_cucumber.png"
