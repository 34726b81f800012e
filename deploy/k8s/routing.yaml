# Routing: the reservation table of every timed route lives in this one
# process, so exactly one replica (Recreate: never two at once).
apiVersion: v1
kind: Service
metadata:
  name: routing
  labels:
    app.kubernetes.io/name: routing
    app.kubernetes.io/component: routing
spec:
  selector:
    app.kubernetes.io/name: routing
  ports:
    - name: grpc
      port: 50052
      targetPort: grpc
    - name: metrics
      port: 9102
      targetPort: metrics
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: routing
  labels:
    app.kubernetes.io/name: routing
    app.kubernetes.io/component: routing
spec:
  replicas: 1
  strategy:
    type: Recreate
  selector:
    matchLabels:
      app.kubernetes.io/name: routing
  template:
    metadata:
      labels:
        app.kubernetes.io/name: routing
        app.kubernetes.io/component: routing
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9102"
        prometheus.io/path: /metrics
    spec:
      terminationGracePeriodSeconds: 15
      securityContext:
        runAsNonRoot: true
        runAsUser: 65534
        runAsGroup: 65534
      containers:
        - name: routing
          image: forklane/forklane:local
          # Routing keeps no clock: every request carries its warehouse time.
          command: ["forklane-routing"]
          args:
            - --map=/usr/share/forklane/scenarios/paper-warehouse.json
            - --listen=0.0.0.0:50052
            - --metrics_listen=0.0.0.0:9102
            - --margin=5
          ports:
            - name: grpc
              containerPort: 50052
            - name: metrics
              containerPort: 9102
          readinessProbe:
            grpc:
              port: 50052
              service: forklane.routing.v1.Routing
            periodSeconds: 5
          livenessProbe:
            grpc:
              port: 50052
            periodSeconds: 10
            failureThreshold: 3
          resources:
            requests: {cpu: 200m, memory: 128Mi}
            limits: {cpu: "1", memory: 512Mi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
