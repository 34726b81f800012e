# The simulated forklifts, a scalable StatefulSet: pod forklift-k is forklift
# F<k+1> starting (and parked, its home) at entry k of FORKLIFT_NODES
# (deploy/bin/forklane-forklift-start). The stable pod names keep each
# forklift's identity across restarts. Scale with
#   kubectl -n forklane scale statefulset forklift --replicas=7
# up to the number of listed nodes (the paper map has 6 depots and a charger).
apiVersion: v1
kind: Service
metadata:
  name: forklift
  labels:
    app.kubernetes.io/name: forklift
    app.kubernetes.io/component: forklift
spec:
  clusterIP: None
  selector:
    app.kubernetes.io/name: forklift
  ports:
    - name: metrics
      port: 9100
      targetPort: metrics
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: forklift
  labels:
    app.kubernetes.io/name: forklift
    app.kubernetes.io/component: forklift
spec:
  serviceName: forklift
  replicas: 6
  podManagementPolicy: Parallel
  selector:
    matchLabels:
      app.kubernetes.io/name: forklift
  template:
    metadata:
      labels:
        app.kubernetes.io/name: forklift
        app.kubernetes.io/component: forklift
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9100"
        prometheus.io/path: /metrics
    spec:
      terminationGracePeriodSeconds: 10
      securityContext:
        runAsNonRoot: true
        runAsUser: 65534
        runAsGroup: 65534
      containers:
        - name: forklift
          image: forklane/forklane:local
          command: ["forklane-forklift-start"]
          args:
            - --map=/usr/share/forklane/scenarios/paper-warehouse.json
            - --fleet=fleet-monitor:50054
            - --metrics_listen=0.0.0.0:9100
          env:
            - name: FORKLIFT_NODES
              value: "D1 D2 D3 D4 D5 D6 CH"
            - name: FORKLANE_CLOCK_EPOCH
              valueFrom:
                configMapKeyRef: {name: forklane-clock, key: FORKLANE_CLOCK_EPOCH}
            - name: FORKLANE_TIME_SCALE
              valueFrom:
                configMapKeyRef: {name: forklane-clock, key: FORKLANE_TIME_SCALE}
          ports:
            - name: metrics
              containerPort: 9100
          # Ready once linked to the fleet monitor; alive while it serves metrics.
          readinessProbe:
            exec:
              command: ["forklane-http-check", "127.0.0.1", "9100", "/metrics", "^forklane_forklift_connected 1"]
            periodSeconds: 5
          livenessProbe:
            httpGet:
              path: /metrics
              port: metrics
            periodSeconds: 10
            failureThreshold: 3
          resources:
            requests: {cpu: 50m, memory: 32Mi}
            limits: {cpu: 500m, memory: 128Mi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
