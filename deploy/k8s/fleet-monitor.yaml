# The fleet monitor: one stream per forklift and the fleet's live state, in
# memory, so one replica (Recreate). After a restart the forklifts reconnect
# and report their poses again.
apiVersion: v1
kind: Service
metadata:
  name: fleet-monitor
  labels:
    app.kubernetes.io/name: fleet-monitor
    app.kubernetes.io/component: fleet-monitor
spec:
  selector:
    app.kubernetes.io/name: fleet-monitor
  ports:
    - name: grpc
      port: 50054
      targetPort: grpc
    - name: metrics
      port: 9104
      targetPort: metrics
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: fleet-monitor
  labels:
    app.kubernetes.io/name: fleet-monitor
    app.kubernetes.io/component: fleet-monitor
spec:
  replicas: 1
  strategy:
    type: Recreate
  selector:
    matchLabels:
      app.kubernetes.io/name: fleet-monitor
  template:
    metadata:
      labels:
        app.kubernetes.io/name: fleet-monitor
        app.kubernetes.io/component: fleet-monitor
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9104"
        prometheus.io/path: /metrics
    spec:
      terminationGracePeriodSeconds: 15
      securityContext:
        runAsNonRoot: true
        runAsUser: 65534
        runAsGroup: 65534
      containers:
        - name: fleet-monitor
          image: forklane/forklane:local
          command: ["forklane-fleet-monitor"]
          args:
            - --clock_epoch=$(FORKLANE_CLOCK_EPOCH)
            - --time_scale=$(FORKLANE_TIME_SCALE)
            - --map=/usr/share/forklane/scenarios/paper-warehouse.json
            - --listen=0.0.0.0:50054
            - --metrics_listen=0.0.0.0:9104
            - --routing=routing:50052
            - --allocation=allocation:50053
          env:
            - name: FORKLANE_CLOCK_EPOCH
              valueFrom:
                configMapKeyRef: {name: forklane-clock, key: FORKLANE_CLOCK_EPOCH}
            - name: FORKLANE_TIME_SCALE
              valueFrom:
                configMapKeyRef: {name: forklane-clock, key: FORKLANE_TIME_SCALE}
          ports:
            - name: grpc
              containerPort: 50054
            - name: metrics
              containerPort: 9104
          readinessProbe:
            grpc:
              port: 50054
              service: forklane.fleet.v1.FleetMonitor
            periodSeconds: 5
          livenessProbe:
            grpc:
              port: 50054
            periodSeconds: 10
            failureThreshold: 3
          resources:
            requests: {cpu: 200m, memory: 64Mi}
            limits: {cpu: "1", memory: 256Mi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
