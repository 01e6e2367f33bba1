# The bearer token `mograph serve --token` requires for POST and DELETE. Replace the
# value before applying, or create it directly:
#   kubectl create secret generic mograph-token --from-literal=token="$(openssl rand -hex 32)"
apiVersion: v1
kind: Secret
metadata:
  name: mograph-token
  labels: {app.kubernetes.io/name: mograph}
type: Opaque
stringData:
  token: replace-me-with-a-long-random-string
