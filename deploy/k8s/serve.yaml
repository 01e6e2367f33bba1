# The HTTP service: `mograph serve` on port 8080, its store on the mograph-store volume,
# the `default` graph built in the background from /data/clips (read-only mount of
# mograph-data), POST/DELETE guarded by the token in the mograph-token Secret.
# Readiness and liveness: GET /healthz. One replica: the store volume is ReadWriteOnce
# and the store belongs to one process. SIGTERM (pod shutdown) lets requests in flight
# finish; terminationGracePeriodSeconds leaves room for the longest search deadline.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: mograph-serve
  labels: {app.kubernetes.io/name: mograph, app.kubernetes.io/component: serve}
spec:
  replicas: 1
  strategy: {type: Recreate}
  selector:
    matchLabels: {app.kubernetes.io/name: mograph, app.kubernetes.io/component: serve}
  template:
    metadata:
      labels: {app.kubernetes.io/name: mograph, app.kubernetes.io/component: serve}
    spec:
      terminationGracePeriodSeconds: 30
      securityContext: {runAsNonRoot: true, runAsUser: 10001, runAsGroup: 10001, fsGroup: 10001}
      containers:
        - name: serve
          image: mograph:latest
          imagePullPolicy: IfNotPresent
          env:
            - name: MOGRAPH_TOKEN
              valueFrom:
                secretKeyRef: {name: mograph-token, key: token}
          args: [serve, --host, 0.0.0.0, --port, "8080", --data-dir, /store, --bvh, /data/clips,
                 --token, $(MOGRAPH_TOKEN), --quiet]
          ports:
            - {name: http, containerPort: 8080}
          readinessProbe:
            httpGet: {path: /healthz, port: http}
            periodSeconds: 5
            failureThreshold: 3
          livenessProbe:
            httpGet: {path: /healthz, port: http}
            initialDelaySeconds: 10
            periodSeconds: 10
            failureThreshold: 6
          resources:
            requests: {cpu: "1", memory: 1Gi}
            limits: {cpu: "2", memory: 4Gi}
          volumeMounts:
            - {name: data, mountPath: /data, readOnly: true}
            - {name: store, mountPath: /store}
      volumes:
        - name: data
          persistentVolumeClaim: {claimName: mograph-data}
        - name: store
          persistentVolumeClaim: {claimName: mograph-store}
---
apiVersion: v1
kind: Service
metadata:
  name: mograph
  labels: {app.kubernetes.io/name: mograph, app.kubernetes.io/component: serve}
spec:
  selector: {app.kubernetes.io/name: mograph, app.kubernetes.io/component: serve}
  ports:
    - {name: http, port: 80, targetPort: http}
