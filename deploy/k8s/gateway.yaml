# The gateway: the public API (REST :8080, gRPC :50051). It keeps no state,
# so it scales out; expose the Service through your ingress or load balancer.
apiVersion: v1
kind: Service
metadata:
  name: gateway
  labels:
    app.kubernetes.io/name: gateway
    app.kubernetes.io/component: gateway
spec:
  selector:
    app.kubernetes.io/name: gateway
  ports:
    - name: http
      port: 8080
      targetPort: http
    - name: grpc
      port: 50051
      targetPort: grpc
    - name: metrics
      port: 9101
      targetPort: metrics
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: gateway
  labels:
    app.kubernetes.io/name: gateway
    app.kubernetes.io/component: gateway
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: gateway
  template:
    metadata:
      labels:
        app.kubernetes.io/name: gateway
        app.kubernetes.io/component: gateway
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9101"
        prometheus.io/path: /metrics
    spec:
      terminationGracePeriodSeconds: 15
      securityContext:
        runAsNonRoot: true
        runAsUser: 65534
        runAsGroup: 65534
      containers:
        - name: gateway
          image: forklane/forklane:local
          command: ["forklane-gateway"]
          args:
            - --clock_epoch=$(FORKLANE_CLOCK_EPOCH)
            - --time_scale=$(FORKLANE_TIME_SCALE)
            - --listen=0.0.0.0:50051
            - --http_listen=0.0.0.0:8080
            - --metrics_listen=0.0.0.0:9101
            - --allocation=allocation:50053
            - --fleet=fleet-monitor:50054
            - --routing=routing:50052
          env:
            - name: FORKLANE_CLOCK_EPOCH
              valueFrom:
                configMapKeyRef: {name: forklane-clock, key: FORKLANE_CLOCK_EPOCH}
            - name: FORKLANE_TIME_SCALE
              valueFrom:
                configMapKeyRef: {name: forklane-clock, key: FORKLANE_TIME_SCALE}
          ports:
            - name: http
              containerPort: 8080
            - name: grpc
              containerPort: 50051
            - name: metrics
              containerPort: 9101
          readinessProbe:
            grpc:
              port: 50051
              service: forklane.gateway.v1.Gateway
            periodSeconds: 5
          livenessProbe:
            grpc:
              port: 50051
            periodSeconds: 10
            failureThreshold: 3
          resources:
            requests: {cpu: 100m, memory: 64Mi}
            limits: {cpu: "1", memory: 256Mi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
