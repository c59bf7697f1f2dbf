#!/usr/bin/env bash
# Same-process timing of builds of cram-core (docs/benchmarks.md, "Fifth pass" and "Sixth pass"):
#   benches/ab/ab.sh [--rounds N] [--mode net|trial|all] REV [REV...]
# Each REV (any git revision; `.` is the working tree as it is; `REV+PATCH[+PATCH...]` is REV
# with those patches applied, paths relative to the repository's root, such as the timing-only
# bounds in benches/ab/bounds/) is checked out in its own worktree under $AB_DIR (default
# /tmp/cram-ab), given its own crate version so that Cargo links them side by side, and timed
# by harness.rs in one process, alternating batches. The first build is the reference of the
# printed ratios; with one build, only its times are of use. `--rounds` counts batches of 500
# evaluations; the trial mode runs a tenth as many whole trials (at least 8). Pinned to CPU 0
# where `taskset` exists.
set -euo pipefail
root=$(git -C "$(dirname "$0")" rev-parse --show-toplevel)
dir=${AB_DIR:-/tmp/cram-ab}
rounds=600 mode=all revs=()
while [ $# -gt 0 ]; do
  case $1 in
    --rounds) rounds=$2; shift 2 ;;
    --mode) mode=$2; shift 2 ;;
    *) revs+=("$1"); shift ;;
  esac
done
[ ${#revs[@]} -ge 1 ] || { echo "usage: $0 [--rounds N] [--mode net|trial|all] REV [REV...]" >&2; exit 2; }
mkdir -p "$dir/crate/src"
deps="" macros="" list="" seen=""
for i in "${!revs[@]}"; do
  spec=${revs[$i]}
  rev=${spec%%+*} patches=()
  [ "$rev" = "$spec" ] || IFS=+ read -ra patches <<< "${spec#*+}"
  if [ "$rev" = "." ]; then
    [ ${#patches[@]} -eq 0 ] || { echo "$0: patch a revision, not the working tree: $spec" >&2; exit 2; }
    # The working tree keeps its version; every other build gets 0.0.<i+1>.
    src=$root label="worktree"
  else
    sha=$(git -C "$root" rev-parse --short "$rev")
    key=$sha label=$sha files=()
    for p in "${patches[@]}"; do
      case $p in /*) f=$p ;; *) f=$root/$p ;; esac
      [ -f "$f" ] || { echo "$0: no patch $p (in $spec)" >&2; exit 2; }
      files+=("$f") label+="+$(basename "$p" .patch)"
    done
    # A patched build's worktree is named by the patches' contents, so an edited patch is a new build.
    [ ${#files[@]} -eq 0 ] || key+="-$(cat "${files[@]}" | git hash-object --stdin | cut -c1-10)"
    src="$dir/wt-$key"
    case " $seen " in
      *" $key "*) echo "$0: $spec is $label twice; give each build once" >&2; exit 2 ;;
    esac
    seen+=" $key"
    if [ ! -d "$src" ]; then
      git -C "$root" worktree add --force --detach "$src" "$sha" >/dev/null
      for f in "${files[@]}"; do
        git -C "$src" apply "$f" || { echo "$0: $f does not apply to $sha" >&2; rm -rf "$src"; git -C "$root" worktree prune; exit 2; }
      done
    fi
    version="0.0.$((i + 1))"
    # The workspace's version, and the crate's own where it does not inherit it.
    for manifest in "$src/Cargo.toml" "$src/crates/cram-core/Cargo.toml"; do
      sed -i "0,/^version = \".*\"/s//version = \"$version\"/" "$manifest"
    done
  fi
  deps+="v$i = { package = \"cram-core\", path = \"$src/crates/cram-core\" }"$'\n'
  macros+="harness!(h$i, v$i);"$'\n'
  list+="(\"$label\", h$i::new()), "
done
cat > "$dir/crate/Cargo.toml" <<TOML
[package]
name = "abbench"
version = "0.0.0"
edition = "2021"
publish = false

[dependencies]
$deps
# The release profile of the workspace, for every build alike.
[profile.release]
lto = "fat"
codegen-units = 1
panic = "unwind"

[workspace]
TOML
cp "$root/benches/ab/harness.rs" "$dir/crate/src/main.rs"
printf '%sfn builds() -> Vec<(&'"'"'static str, Box<dyn Bench>)> {\n    vec![%s]\n}\n' "$macros" "$list" > "$dir/crate/src/builds.rs"
CARGO_TARGET_DIR="$dir/target" cargo build --quiet --release --manifest-path "$dir/crate/Cargo.toml"
pin=() ; command -v taskset >/dev/null && pin=(taskset -c 0)
"${pin[@]}" "$dir/target/release/abbench" "$mode" "$rounds"
