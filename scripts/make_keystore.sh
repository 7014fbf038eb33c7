#!/usr/bin/env bash
# Make an SROS2-layout DDS-Security keystore with the openssl CLI only (no sros2, no Python
# cryptography): one CA for identities and permissions, and for each enclave a certificate,
# a key, a signed governance (authentication + encryption of everything on the domain) and
# signed permissions (the enclave may publish and subscribe on every topic of the domain).
#
# Usage: scripts/make_keystore.sh KEYSTORE_DIR [ENCLAVE ...]   (default enclaves: the hrc
#        nodes /hrc/world /hrc/human /hrc/belief_tracker /hrc/planner /hrc/recorder /hrc/test)
# Environment: HRC_KEYSTORE_DOMAIN domain id range in the permissions (default 0-232),
#              HRC_KEYSTORE_DAYS certificate validity (default 3650).
# Then run every node with:
#   ROS_SECURITY_KEYSTORE=KEYSTORE_DIR ROS_SECURITY_ENABLE=true ROS_SECURITY_STRATEGY=Enforce
#   and --ros-args --enclave /hrc/<node>   (or ROS_SECURITY_ENCLAVE_OVERRIDE=/hrc/<node>)
# It needs a Fast DDS built with security (-DSECURITY=ON); see docs/SROS2.md for whether the
# one installed has it.
set -euo pipefail
[ $# -ge 1 ] && [ "$1" != -h ] && [ "$1" != --help ] || { sed -n '2,16p' "$0" | sed 's/^# \{0,1\}//'; exit 2; }
KS="$1"; shift
ENCLAVES=("$@")
[ ${#ENCLAVES[@]} -gt 0 ] || ENCLAVES=(/hrc/world /hrc/human /hrc/belief_tracker /hrc/planner /hrc/recorder /hrc/test)
DOMAINS="${HRC_KEYSTORE_DOMAIN:-0-232}"
DAYS="${HRC_KEYSTORE_DAYS:-3650}"
DMIN="${DOMAINS%-*}"; DMAX="${DOMAINS#*-}"
command -v openssl >/dev/null || { echo "make_keystore.sh: openssl not found" >&2; exit 1; }

mkdir -p "$KS/public" "$KS/private" "$KS/enclaves"
KS="$(cd "$KS" && pwd)"
NOW="$(date -u +%Y-%m-%dT%H:%M:%S)"
UNTIL="$(date -u -d "+$DAYS days" +%Y-%m-%dT%H:%M:%S)"

# --- the CA (identity CA = permissions CA, as sros2 does) -----------------------------------
if [ ! -f "$KS/private/ca.key.pem" ]; then
  openssl ecparam -name prime256v1 -genkey -noout -out "$KS/private/ca.key.pem"
  openssl req -new -x509 -sha256 -days "$DAYS" -key "$KS/private/ca.key.pem" \
    -out "$KS/public/ca.cert.pem" -subj "/CN=hrc_keystore_ca" \
    -addext "basicConstraints=critical,CA:TRUE"
fi
for n in identity_ca permissions_ca; do
  ln -sf ca.cert.pem "$KS/public/$n.cert.pem"
  ln -sf ca.key.pem "$KS/private/$n.key.pem"
done

sign() {  # sign IN.xml OUT.p7s: S/MIME signature by the permissions CA, as DDS-Security wants
  openssl smime -sign -text -in "$1" -out "$2" -signer "$KS/public/permissions_ca.cert.pem" \
    -inkey "$KS/private/permissions_ca.key.pem"
}

# --- governance: authenticated discovery and liveliness, encrypted and signed data ---------
GOV="$KS/public/governance.xml"
cat > "$GOV" <<XML
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains><id_range><min>$DMIN</min><max>$DMAX</max></id_range></domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>SIGN</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
XML
sign "$GOV" "$KS/public/governance.p7s"

# --- one identity and permission set per enclave ---------------------------------------------
for enclave in "${ENCLAVES[@]}"; do
  case "$enclave" in /*) ;; *) echo "make_keystore.sh: enclave '$enclave' must start with /" >&2; exit 2 ;; esac
  d="$KS/enclaves${enclave}"
  mkdir -p "$d"
  cn="${enclave}"
  openssl ecparam -name prime256v1 -genkey -noout -out "$d/key.pem"
  openssl req -new -sha256 -key "$d/key.pem" -out "$d/req.csr" -subj "/CN=${cn//\//\\/}"
  openssl x509 -req -sha256 -days "$DAYS" -in "$d/req.csr" -CA "$KS/public/identity_ca.cert.pem" \
    -CAkey "$KS/private/identity_ca.key.pem" -CAcreateserial -CAserial "$KS/private/ca.srl" \
    -out "$d/cert.pem" 2>/dev/null
  rm -f "$d/req.csr"
  cat > "$d/permissions.xml" <<XML
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="$cn">
      <subject_name>CN=$cn</subject_name>
      <validity><not_before>$NOW</not_before><not_after>$UNTIL</not_after></validity>
      <allow_rule>
        <domains><id_range><min>$DMIN</min><max>$DMAX</max></id_range></domains>
        <publish><topics><topic>*</topic></topics></publish>
        <subscribe><topics><topic>*</topic></topics></subscribe>
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
XML
  sign "$d/permissions.xml" "$d/permissions.p7s"
  cp "$KS/public/governance.p7s" "$d/governance.p7s"
  cp "$GOV" "$d/governance.xml"
  cp "$KS/public/ca.cert.pem" "$d/identity_ca.cert.pem"
  cp "$KS/public/ca.cert.pem" "$d/permissions_ca.cert.pem"
  echo "enclave $enclave: $d"
done
echo "keystore $KS (CA $KS/public/ca.cert.pem)"
