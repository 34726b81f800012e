# Kustomize base of a Forklane warehouse on Kubernetes (docs/deployment.md,
# "Larger than one machine"). Render with `kubectl kustomize deploy/k8s`,
# apply with `kubectl apply -k deploy/k8s`; overlays change the image, the
# clock, the map or the number of forklifts. Checked offline by
# tests/e2e/manifests_test.sh (yamllint and tests/e2e/k8s_check.py); not run
# on a cluster by the tests.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: forklane
commonLabels:
  app.kubernetes.io/part-of: forklane
resources:
  - namespace.yaml
  - routing.yaml
  - allocation.yaml
  - fleet-monitor.yaml
  - gateway.yaml
  - forklift.yaml
# The shared warehouse clock of every process: (wall time - epoch) x scale.
# Keep the epoch for the life of the warehouse (the order database holds
# warehouse times); a change rolls every pod, since the generated name changes.
generatorOptions:
  labels:
    app.kubernetes.io/name: forklane-clock
configMapGenerator:
  - name: forklane-clock
    literals:
      - FORKLANE_CLOCK_EPOCH=1767225600
      - FORKLANE_TIME_SCALE=1
# Push the image built by deploy/Dockerfile to your registry and name it here.
images:
  - name: forklane/forklane
    newName: forklane/forklane
    newTag: local
