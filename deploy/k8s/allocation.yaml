# Task allocation: the orders, in SQLite on its own volume. SQLite has one
# writer, so one replica; the StatefulSet keeps its claim across restarts and
# rescheduling.
apiVersion: v1
kind: Service
metadata:
  name: allocation
  labels:
    app.kubernetes.io/name: allocation
    app.kubernetes.io/component: task-allocation
spec:
  selector:
    app.kubernetes.io/name: allocation
  ports:
    - name: grpc
      port: 50053
      targetPort: grpc
    - name: metrics
      port: 9103
      targetPort: metrics
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: allocation
  labels:
    app.kubernetes.io/name: allocation
    app.kubernetes.io/component: task-allocation
spec:
  serviceName: allocation
  replicas: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: allocation
  template:
    metadata:
      labels:
        app.kubernetes.io/name: allocation
        app.kubernetes.io/component: task-allocation
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9103"
        prometheus.io/path: /metrics
    spec:
      terminationGracePeriodSeconds: 15
      securityContext:
        runAsNonRoot: true
        runAsUser: 65534
        runAsGroup: 65534
        fsGroup: 65534
      containers:
        - name: allocation
          image: forklane/forklane:local
          command: ["forklane-allocation"]
          args:
            - --clock_epoch=$(FORKLANE_CLOCK_EPOCH)
            - --time_scale=$(FORKLANE_TIME_SCALE)
            - --map=/usr/share/forklane/scenarios/paper-warehouse.json
            - --db=/var/lib/forklane/orders/orders.db
            - --listen=0.0.0.0:50053
            - --metrics_listen=0.0.0.0:9103
            - --routing=routing:50052
            - --fleet=fleet-monitor:50054
          env:
            - name: FORKLANE_CLOCK_EPOCH
              valueFrom:
                configMapKeyRef: {name: forklane-clock, key: FORKLANE_CLOCK_EPOCH}
            - name: FORKLANE_TIME_SCALE
              valueFrom:
                configMapKeyRef: {name: forklane-clock, key: FORKLANE_TIME_SCALE}
          ports:
            - name: grpc
              containerPort: 50053
            - name: metrics
              containerPort: 9103
          volumeMounts:
            - name: orders
              mountPath: /var/lib/forklane/orders
          readinessProbe:
            grpc:
              port: 50053
              service: forklane.allocation.v1.TaskAllocation
            periodSeconds: 5
          livenessProbe:
            grpc:
              port: 50053
            periodSeconds: 10
            failureThreshold: 3
          resources:
            requests: {cpu: 100m, memory: 64Mi}
            limits: {cpu: "1", memory: 256Mi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
  volumeClaimTemplates:
    - metadata:
        name: orders
      spec:
        accessModes: ["ReadWriteOnce"]
        resources:
          requests:
            storage: 1Gi
