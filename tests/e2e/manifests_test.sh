#!/usr/bin/env bash
# Offline checks of the deployment files, run by .ci/run (no Docker engine or
# cluster needed): yamllint on every YAML file of deploy/ and
# docker-compose.yml, `promtool check config` on the Prometheus
# configuration, tests/e2e/k8s_check.py (references between the objects) and
# tests/e2e/k8s_schema_check.py (every field against the types of Debian's
# Kubernetes client) on the Kubernetes manifests, read from deploy/k8s/ and,
# when a kubectl is installed, also as rendered by `kubectl kustomize`.
set -euo pipefail

readonly PROGRAM="manifests_test"
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
readonly ROOT

usage() {
  cat <<'EOF'
usage: tests/e2e/manifests_test.sh

Lints and checks docker-compose.yml, deploy/prometheus/prometheus.yml and the
kustomize base deploy/k8s/ offline. Installs yamllint, python3-yaml and
python3-kubernetes (Debian packages) when missing and run as root. Prints one line per check and
"manifests_test: N passed, N failed".
EOF
}

case "${1:-}" in
  -h | --help) usage; exit 0 ;;
  "") ;;
  *) echo "$PROGRAM: unknown argument '$1' (see --help)" >&2; exit 1 ;;
esac

missing=()
command -v yamllint >/dev/null || missing+=(yamllint)
python3 -c 'import yaml' 2>/dev/null || missing+=(python3-yaml)
# Debian's Kubernetes client, for the types of the schema check (Debian's python3).
/usr/bin/python3 -c 'import kubernetes, yaml' 2>/dev/null || missing+=(python3-kubernetes python3-yaml)
command -v promtool >/dev/null || missing+=(prometheus)
if [[ ${#missing[@]} -gt 0 ]]; then
  if [[ $(id -u) -ne 0 ]]; then
    echo "$PROGRAM: error: missing ${missing[*]}; install them (apt-get install ${missing[*]}) or run as root" >&2
    exit 1
  fi
  echo "$PROGRAM: installing ${missing[*]}"
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

passed=0
failed=0
LOG="$(mktemp)"
trap 'rm -f "$LOG"' EXIT

# Runs one check; prints its result and, when it fails, its output.
check() {
  local what="$1"
  shift
  if "$@" >"$LOG" 2>&1; then
    passed=$((passed + 1))
    echo "$PROGRAM: ok: $what"
  else
    failed=$((failed + 1))
    echo "$PROGRAM: FAILED: $what:"
    sed 's/^/    /' "$LOG"
  fi
}

cd "$ROOT"
mapfile -t yaml_files < <(find deploy docker-compose.yml tests/e2e -name '*.yml' -o -name '*.yaml' | sort)
check "yamllint (${#yaml_files[@]} files)" yamllint -s -c tests/e2e/yamllint.yaml "${yaml_files[@]}"
check "promtool check config deploy/prometheus/prometheus.yml" promtool check config deploy/prometheus/prometheus.yml
check "k8s_check deploy/k8s" python3 tests/e2e/k8s_check.py deploy/k8s
check "k8s_schema_check deploy/k8s/*.yaml (the API's types)" /usr/bin/python3 tests/e2e/k8s_schema_check.py deploy/k8s/*.yaml
# The schema check can fail: a misspelled field and a string for a number are refused.
refuses_bad_manifest() {
  local out
  if out="$(/usr/bin/python3 tests/e2e/k8s_schema_check.py "$1")"; then
    echo "accepted: $out"
    return 1
  fi
  echo "$out"
  grep -q "contanerPort: unknown field" <<<"$out" && grep -q "replicas: must be an integer" <<<"$out"
}
bad="$(mktemp)"
sed 's/containerPort:/contanerPort:/; s/replicas: 6/replicas: "6"/' deploy/k8s/forklift.yaml >"$bad"
check "k8s_schema_check refuses a misspelled field and a wrong type" refuses_bad_manifest "$bad"
rm -f "$bad"
if command -v kubectl >/dev/null; then
  rendered="$(mktemp)"
  if kubectl kustomize deploy/k8s >"$rendered" 2>"$LOG"; then
    check "k8s_check of 'kubectl kustomize deploy/k8s' ($(kubectl version --client 2>/dev/null | head -n 1))" \
      python3 tests/e2e/k8s_check.py --rendered "$rendered"
    check "k8s_schema_check of the rendered kustomization" /usr/bin/python3 tests/e2e/k8s_schema_check.py "$rendered"
  else
    failed=$((failed + 1))
    echo "$PROGRAM: FAILED: kubectl kustomize deploy/k8s:"
    sed 's/^/    /' "$LOG"
  fi
  rm -f "$rendered"
else
  echo "$PROGRAM: note: no kubectl, so the kustomization was not rendered (k8s_check read its files)"
fi
if command -v docker-compose >/dev/null; then
  check "docker-compose config -q" docker-compose -f docker-compose.yml config -q
fi

echo "$PROGRAM: $passed passed, $failed failed"
[[ $failed -eq 0 ]]
