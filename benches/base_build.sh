# Sourced by the benches that pair an earlier revision's binary with the working tree's:
# `build_base REV` builds REV in a git worktree under target/compare/ (kept, so a second call
# only rebuilds what changed) and the working tree with `cargo build --release`, and sets
# base_bin and new_bin to the two binaries. NAME is the calling script's name, for messages.
build_base() {
  local rev=$1 name=$2 tree=target/compare/base
  git rev-parse --verify --quiet "$rev^{commit}" >/dev/null || { echo "$name: '$rev' is not a commit" >&2; exit 2; }
  if [[ -d "$tree" ]]; then
    git -C "$tree" checkout --quiet --detach "$rev"
  else
    mkdir -p target/compare
    git worktree prune
    git worktree add --quiet --detach "$tree" "$rev"
  fi
  echo "building $rev ($(git rev-parse --short "$rev")) in $tree" >&2
  (cd "$tree" && CARGO_TARGET_DIR="$PWD/../target" cargo build --release --quiet)
  echo "building the working tree" >&2
  cargo build --release --quiet
  base_bin=target/compare/target/release/keelsim
  new_bin=target/release/keelsim
}
