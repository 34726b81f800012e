apiVersion: v1
kind: Namespace
metadata:
  name: forklane
  labels:
    app.kubernetes.io/name: forklane
